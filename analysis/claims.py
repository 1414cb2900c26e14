"""The claims table: one row per quantitative claim of Sections 7, 7.1 and 8, each judged by one
rule of :mod:`analysis.verdicts` on what the log holds.

Every value on our side is computed here from the log's frames (``trials``, and the storage and
bed → elevator results of :mod:`analysis.distortions`); every value on the paper's side comes
from :mod:`analysis.paper`. The rules are rules over whatever the log says: nothing here is
tuned to one run's numbers.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from analysis import distortions, metrics, paper
from analysis import verdicts as V

#: The covert judgement of the headline (Section 7: the goal identified by eye; see verdicts).
HEADLINE = V.CLOSEST_METHOD
STORAGE_COND, ELEVATOR_COND = "storage-tv", "bed-elevator"


@dataclass
class Claim:
    key: str
    claim: str
    section: str
    paper: str
    ours: str
    sample: str
    verdict: str
    rule: str

    def row(self) -> dict:
        return asdict(self)


def _cond(c: str) -> str:
    return c.replace("-", " → ").replace("tv", "TV")


def _pct3(x, lo, hi) -> str:
    return "–" if pd.isna(x) else f"{100 * x:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}]" if pd.notna(lo) else f"{100 * x:.0f} %"


def _s(x, lo=np.nan, hi=np.nan, unit=" s", fmt=".1f") -> str:
    if pd.isna(x):
        return "–"
    core = f"{x:{fmt}}{unit}"
    return core + (f" [{lo:{fmt}}, {hi:{fmt}}]" if pd.notna(lo) else "")


def _p(p) -> str:
    from analysis.text import p_text

    return p_text(p)


def _shares(trials: pd.DataFrame, outcome: str, seed: int) -> dict[str, tuple[float, float, float]]:
    g = metrics.goal_rates(trials, (), outcome=outcome, seed=seed)
    if not len(g) or g["n"].iloc[0] == 0:
        return {}
    r = g.iloc[0]
    return {o: (r[o], r[f"{o}_lo"], r[f"{o}_hi"]) for o in metrics.OUTCOMES}


def _judged(trials: pd.DataFrame, mode: str) -> tuple[pd.DataFrame, str]:
    """A mode's runs and its outcome column: overt by the true path, covert by the headline."""
    oc = "outcome" if mode == "overt" else metrics.JUDGEMENTS[HEADLINE][0]
    return trials[trials["mode"] == mode], oc


def _goal_times(trials: pd.DataFrame, mode: str, condition: str) -> np.ndarray:
    """The time the correct goal was first reached, by the headline judgement, in the correct runs
    of a condition: the analogue of the paper's typical successful runs (Figures 10, 11), whose
    covert simulations the paper ended where the goal was seen; ours run on to rest or the limit."""
    g, oc = _judged(trials[trials["condition"] == condition], mode)
    tc = "goal_time_s" if mode == "overt" else metrics.JUDGEMENTS[HEADLINE][1]
    return g.loc[g[oc] == "correct", tc].to_numpy(float)


GOAL_TIME_SAMPLE = "time the correct goal was first reached (overt true path, covert imagined place), correct runs"


def _durations(trials: pd.DataFrame, mode: str, condition: str | None = None) -> np.ndarray:
    g = trials[trials["mode"] == mode]
    if condition is not None:
        g = g[g["condition"] == condition]
    return (g["n_steps"].to_numpy(float) * 0.05) if len(g) else np.zeros(0)


# ------------------------------------------------------------------ the claims
def goal_split(trials, seed) -> list[Claim]:
    out = []
    for mode in metrics.MODES:
        g, oc = _judged(trials, mode)
        sh = _shares(g, oc, seed) if len(g) else {}
        v, why = V.split_rule(sh, paper.GOAL_RATES[mode]) if sh else (V.NOT_MEASURABLE, f"no {mode} runs")
        label = ("true path" if mode == "overt" else
                 f"imagined place (`{metrics.JUDGEMENTS[HEADLINE][0]}`; closest to the paper's by-eye judgement)")
        out.append(Claim(f"{mode}_split", f"{mode} runs: correct / other goal / failed", "7", paper.rate_text(mode),
                         " / ".join(_pct3(*sh[o]) for o in metrics.OUTCOMES) if sh else "–",
                         f"all {len(g)} {mode} runs; {label}", v, why))
    return out


def any_goal(trials, seed) -> Claim:
    ours = {}
    for mode in metrics.MODES:
        g, oc = _judged(trials, mode)
        hit = g[oc].isin(["correct", "wrong_goal"]).to_numpy(float)
        lo, hi = metrics.proportion_ci(hit, seed=seed)
        ours[mode] = (float(hit.mean()) if len(hit) else np.nan, lo, hi)
    v, why = V.paired_shares_rule(ours, paper.ANY_GOAL, lower="covert")
    return Claim("any_goal", "any goal reached: covert below overt", "8",
                 f"covert {paper.ANY_GOAL['covert']:.0%}, overt {paper.ANY_GOAL['overt']:.0%}",
                 f"covert {_pct3(*ours['covert'])}, overt {_pct3(*ours['overt'])}",
                 "all runs; overt true path, covert imagined place", v, why)


def covert_better(trials, seed) -> Claim:
    k = {}
    for mode in metrics.MODES:
        g, oc = _judged(trials, mode)
        k[mode] = (int((g[oc] == "correct").sum()), len(g))
    v, why, _ = V.better_rule(k["covert"], k["overt"])
    return Claim("covert_better", "correct goal more often covert than overt (\"significantly better\")", "8",
                 f"covert {paper.GOAL_RATES['covert']['correct']:.0%} against overt "
                 f"{paper.GOAL_RATES['overt']['correct']:.0%}; no test named",
                 f"covert {k['covert'][0]}/{k['covert'][1]}, overt {k['overt'][0]}/{k['overt'][1]}",
                 "all runs; overt true path, covert imagined place; Fisher's exact test (ours)", v, why)


def h1(trials, seed) -> Claim:
    g, oc = _judged(trials, "covert")
    rates = {c: float((x[oc] == "correct").mean()) for c, x in g.groupby("condition", sort=True)}
    v, why = V.threshold_rule(rates, V.H1_THRESHOLD)
    low = min(rates, key=lambda c: (rates[c], c)) if rates else None
    return Claim("h1", "H1: every condition reenacted covertly", "6, 8", "supported (Figure 7, per condition)",
                 f"lowest: {low} {rates[low]:.0%}" if low else "–",
                 f"covert runs per condition, imagined place; threshold {V.H1_THRESHOLD:.0%} of runs correct (ours: the "
                 "paper states none)", v, why)


def h2_test(trials, seed) -> Claim:
    a, b = _durations(trials, "overt"), _durations(trials, "covert")
    t = metrics.ttests(b, a)
    p = max(t["student_p"], t["welch_p"]) if pd.notna(t["student_p"]) else np.nan
    d, lo, hi = metrics.difference_ci(b, a, "mean", seed=seed)
    v, why = V.difference_rule(d, p, 0, paper.TIME_TEST_P_BELOW)
    return Claim("h2_times", "H2: overt and covert execution times differ (two-tailed t-test over all runs)", "7.1, 8",
                 f"p < {paper.TIME_TEST_P_BELOW}; H2 {paper.CONCLUSIONS['H2']}",
                 f"covert − overt mean {_s(d, lo, hi)} ({'covert longer' if d > 0 else 'covert shorter'}); "
                 f"Student p = {_p(t['student_p'])}, Welch p = {_p(t['welch_p'])}",
                 f"durations of all runs ({len(a)} overt, {len(b)} covert); the larger p judged", v, why)


def strongest_differences(trials, seed) -> Claim:
    diffs = {}
    for c in sorted(set(trials["condition"])):
        a, b = _goal_times(trials, "overt", c), _goal_times(trials, "covert", c)
        ok = min(len(a), len(b)) >= V.MIN_RUNS  # a median of fewer runs is no sample
        diffs[c] = float(np.median(b) - np.median(a)) if ok else np.nan
    v, why = V.top_differences_rule(diffs, paper.STRONGEST_TIME_DIFFERENCES)
    exp = ", ".join(f"{_cond(c)} covert {'longer' if s > 0 else 'shorter'}"
                    for c, s in paper.STRONGEST_TIME_DIFFERENCES.items())
    top = sorted((c for c in diffs if pd.notna(diffs[c])), key=lambda c: (-abs(diffs[c]), c))[:2]
    return Claim("strongest", "strongest time differences between the modes", "7.1", exp,
                 ", ".join(f"{_cond(c)} {diffs[c]:+.1f} s" for c in top) or "–",
                 f"median per condition, covert − overt; {GOAL_TIME_SAMPLE}; conditions with at least "
                 f"{V.MIN_RUNS} correct runs on each side", v, why)


def _ordering(key, claim, section, paper_text, trials, cond, sign, seed, values=None, min_ratio=None,
              sample="") -> Claim:
    if values is None:
        a, b = _goal_times(trials, "overt", cond), _goal_times(trials, "covert", cond)
    else:
        a, b = values
    a, b = np.asarray(a, float), np.asarray(b, float)
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    d, lo, hi = metrics.difference_ci(b, a, "median", seed=seed)
    ma, mb = (np.median(a) if len(a) else np.nan), (np.median(b) if len(b) else np.nan)
    ratio = mb / ma if pd.notna(ma) and ma > 0 else np.nan
    v, why = V.ordering_rule(d, lo, hi, sign, ratio, min_ratio, n=(len(a), len(b)))
    return Claim(key, claim, section, paper_text,
                 f"covert {_s(mb)}, overt {_s(ma)} (medians); difference {_s(d, lo, hi)}",
                 sample or f"{cond}: {GOAL_TIME_SAMPLE} ({len(a)} overt, {len(b)} covert)", v, why)


def storage_claims(trials, storage, seed) -> list[Claim]:
    out = [_ordering("storage_total", "storage → TV: covert runs longer", "7.1",
                     f"covert {paper.STORAGE_TOTAL_S['covert']:g} s, overt {paper.STORAGE_TOTAL_S['overt']:g} s (typical runs)",
                     trials, STORAGE_COND, +1, seed)]
    if not storage.get("available"):
        why = storage.get("note") or "no storage-room result"
        for key, claim in (("storage_exit", "storage → TV: exit from the storage room much later covert"),
                           ("delta_windows", "δ overt against covert over the room periods: no difference"),
                           ("matching_room", "more matching hypotheses in the storage room, both modes"),
                           ("delta_room_covert", "covert: δ larger in the storage room than elsewhere"),
                           ("delta_room_overt", "overt: δ in the storage room not different")):
            out.append(Claim(key, claim, "7.1", "–", "–", "–", V.NOT_MEASURABLE, why))
        return out
    ex = storage["exits"]
    out.append(_ordering("storage_exit", "storage → TV: exit from the storage room much later covert", "7.1",
                         f"covert {paper.STORAGE_EXIT_S['covert']:g} s, overt {paper.STORAGE_EXIT_S['overt']:g} s",
                         trials, STORAGE_COND, +1, seed,
                         values=(ex.loc[ex["mode"] == "overt", "exit_s"], ex.loc[ex["mode"] == "covert", "exit_s"]),
                         min_ratio=V.PROLONGATION_RATIO,
                         sample=f"{STORAGE_COND}: first step outside the room (overt true pose, covert dead-reckoned, "
                                f"as Figure 5B); runs that leave; covert at least {V.PROLONGATION_RATIO:g}× overt "
                                "(issue 16's target)"))
    st = storage["steps"]
    w = distortions.window_means(st, paper.DELTA_WINDOWS_S)
    a, b = w.loc[w["mode"] == "overt", "mean"], w.loc[w["mode"] == "covert", "mean"]
    t = metrics.ttests(b, a)
    d, lo, hi = metrics.difference_ci(b, a, "mean", seed=seed)
    v, why = V.no_difference_rule(d, t["welch_p"])
    out.append(Claim("delta_windows", "δ overt against covert over the room periods: no difference", "7.1",
                     f"p = {paper.DELTA_WINDOWS_P} (0 < t < {paper.DELTA_WINDOWS_S['overt']:g} s overt, "
                     f"0 < t < {paper.DELTA_WINDOWS_S['covert']:g} s covert)",
                     f"covert {_s(t['mean_a'], unit='', fmt='.3f')}, overt {_s(t['mean_b'], unit='', fmt='.3f')}; "
                     f"difference {_s(d, lo, hi, unit='', fmt='.3f')}; Welch p = {_p(t['welch_p'])}",
                     f"{STORAGE_COND}: per-run mean δ of the most confident context in the paper's windows "
                     f"({t['n_b']} overt, {t['n_a']} covert runs); Welch's t-test", v, why))
    parts, texts = [], []
    for mode in metrics.MODES:
        m = distortions.room_means(st[st["mode"] == mode], "n_matching")
        pt = metrics.paired_test(m["in_room"], m["elsewhere"])
        pv, _ = V.difference_rule(pt["diff"], pt["p"], +1, None)
        parts.append(pv)
        texts.append(f"{mode} {m['in_room'].mean():.0f} in room against {m['elsewhere'].mean():.0f} elsewhere "
                     f"(paired p = {_p(pt['p'])}, {pt['n']} runs)")
    v = V.all_of(*parts)
    if v == V.NOT_MEASURABLE:
        why = "too few runs for the test"
    elif V.REPRODUCES in parts:
        why = "larger in the room (paired p < 0.05, the paper's direction) in " + " and ".join(
            m for m, x in zip(metrics.MODES, parts) if x == V.REPRODUCES)
    else:
        why = "significantly larger in the room in neither mode"
    out.append(Claim("matching_room", "more matching hypotheses while in the storage room, both modes (Figure 10C, D)",
                     "7.1", "a relatively large number at the start, lasting until the room exit, overt and covert",
                     "; ".join(texts), f"{STORAGE_COND}: per-run mean number of matching hypotheses in the room and "
                     "elsewhere; paired t-test per mode", v, why))
    for mode in ("covert", "overt"):
        m = distortions.room_means(st[st["mode"] == mode], "delta")
        pt = metrics.paired_test(m["in_room"], m["elsewhere"])
        dd = m["in_room"] - m["elsewhere"]
        _, lo, hi = metrics.difference_ci(dd.dropna(), None, "mean", seed=seed)
        rel, ref = paper.STORAGE_DELTA_P[mode]
        if rel == "<":
            v, why = V.difference_rule(pt["diff"], pt["p"], +1, ref)
            claim = f"{mode}: δ larger in the storage room than elsewhere"
        else:
            v, why = V.no_difference_rule(pt["diff"], pt["p"])
            claim = f"{mode}: δ in the storage room not different from elsewhere"
        tt = storage["tests"].set_index("mode")
        welch = f"; Welch over steps (ours) p = {_p(tt.loc[mode, 'welch_p'])}" if mode in tt.index else ""
        out.append(Claim(f"delta_room_{mode}", claim, "7.1", f"p {rel} {ref}",
                         f"in room − elsewhere {_s(pt['diff'], lo, hi, unit='', fmt='.3f')} "
                         f"({'larger' if pt['diff'] > 0 else 'smaller'} in the room); paired p = {_p(pt['p'])}{welch}",
                         f"{STORAGE_COND}: per-run mean δ of the most confident context, pose in the room against "
                         f"elsewhere ({pt['n']} runs); paired t-test (the paper does not name its sample)", v, why))
    return out


def elevator_claims(trials, abbreviation, seed) -> list[Claim]:
    out = [_ordering("elevator_total", "bed → elevator: covert runs shorter", "7.1",
                     f"covert {paper.ELEVATOR_TOTAL_S['covert']:g} s, overt {paper.ELEVATOR_TOTAL_S['overt']:g} s "
                     "(typical runs)", trials, ELEVATOR_COND, -1, seed)]
    if not abbreviation.get("available"):
        out.append(Claim("lost_segment", "bed → elevator: a segment lost in covert runs only", "7.1", "–", "–", "–",
                         V.NOT_MEASURABLE, abbreviation.get("note") or "no result"))
        return out
    r = abbreviation["runs"]
    k = {m: (int(r.loc[r["mode"] == m, "skip_s"].notna().sum()), int((r["mode"] == m).sum())) for m in metrics.MODES}
    v, why, _ = V.specific_rule(k["covert"], k["overt"])
    out.append(Claim("lost_segment", "bed → elevator: a segment lost in covert runs only", "7.1",
                     "the corridor to the elevator missing in the covert run, present in the overt run",
                     f"a skip in {k['covert'][0]} of {k['covert'][1]} covert and {k['overt'][0]} of {k['overt'][1]} overt runs",
                     f"{ELEVATOR_COND}: the localised percepts jump more than {distortions.SKIP_M:g} m ahead along the "
                     f"route for {distortions.DWELL} steps; Fisher's exact test (ours)", v, why))
    return out


def compute(trials: pd.DataFrame, storage: dict, abbreviation: dict, seed: int = metrics.DEFAULT_SEED) -> list[Claim]:
    """Every claim, in the paper's order."""
    if not len(trials):
        return []
    return (goal_split(trials, seed) + [h1(trials, seed), h2_test(trials, seed), strongest_differences(trials, seed)]
            + storage_claims(trials, storage, seed) + elevator_claims(trials, abbreviation, seed)
            + [any_goal(trials, seed), covert_better(trials, seed)])


def from_log(con, seed: int = metrics.DEFAULT_SEED) -> list[Claim]:
    """The claims of one log (used by the sweep report)."""
    from analysis import data

    data.check_log(con)
    return compute(data.trials(con), distortions.storage_room(con), distortions.abbreviation(con), seed)


def table(claims: list[Claim]) -> pd.DataFrame:
    df = pd.DataFrame([c.row() for c in claims], columns=["key", "claim", "section", "paper", "ours", "sample",
                                                          "verdict", "rule"])
    return df.drop(columns="key").rename(columns={"section": "§", "paper": "paper", "ours": "ours (95 % interval)",
                                                  "sample": "judgement and sample", "rule": "why (the rule)"})


tally = V.tally
