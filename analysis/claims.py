"""The claims table: one row per quantitative claim of Sections 5, 7, 7.1 and 8, each judged by
one rule of :mod:`analysis.verdicts` (one rule per kind of claim: a share, a direction, no
difference, a pattern) on what the log holds; and the same claims over the seeds of a sweep.

Every value on our side is computed here from the log's frames (``trials``, the storage and
bed → elevator results of :mod:`analysis.distortions`, and :func:`log_facts`); every value on
the paper's side comes from :mod:`analysis.paper`. Each claim keeps its parts (a share, an
effect) so that :func:`seed_table` can judge it again with the seed as the unit.

A row is **counted** when it is an independent fact; a **derived** row recombines counted rows'
data (H1 and Section 8 read the same 2 × 3 tables as the splits) and an **alternative** row
judges a counted claim another way (another covert judgement, the goal context's δ): both are
shown and never counted.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
import pandas as pd

from analysis import distortions, metrics, paper
from analysis import verdicts as V
from psl_repro.outcomes import STEP_SECONDS, Outcome
from psl_repro.seeding import bootstrap_rng

#: The covert judgement of the headline times and rates (Section 7; see verdicts).
HEADLINE = V.CLOSEST_METHOD
STORAGE_COND, ELEVATOR_COND = "storage-tv", "bed-elevator"
COUNTED = "counted"
COHERENT_JUMP_M = distortions.COHERENT_JUMP_M  # coherent reenactment (analysis/distortions.py)
KINDS = ("share", "directional", "null", "pattern")


@dataclass
class Part:
    """One judged quantity of a claim at one seed: ``value`` is this seed's statistic on the
    scale the rule judges (a share; an effect; Cohen's d for a null; 1.0/0.0 whether a pattern
    holds), with what the seed-level judgement needs besides."""
    name: str
    kind: str
    value: float
    verdict: str
    k: float = np.nan  # share: successes, runs
    n: float = np.nan
    paper: float = np.nan  # share: the paper's
    sign: int = 0  # directional: the paper's
    ratio: float = np.nan  # directional: covert / overt, checked against min_ratio or max_ratio
    min_ratio: float | None = None
    max_ratio: float | None = None
    at_margins: dict = field(default_factory=dict)  # share: verdict at each of V.SHARE_MARGINS
    why: str = ""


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
    role: str = COUNTED
    kind: str = "pattern"
    combine: str = "single"  # how the parts make the verdict: single, every (V.every), all_of
    parts: list = field(default_factory=list)

    def row(self) -> dict:
        d = asdict(self)
        d.pop("parts")
        return d

    @property
    def counted(self) -> bool:
        return self.role == COUNTED

    def at_margin(self, margin: float) -> str:
        """The verdict at another share margin (share claims; others keep theirs)."""
        if self.kind != "share":
            return self.verdict
        return _combine(self.combine, [p.at_margins.get(margin, p.verdict) for p in self.parts])


def _combine(how: str, verdicts: list[str]) -> str:
    if how == "every":
        return V.every(verdicts)
    if how == "all_of":
        return V.all_of(*verdicts)
    return verdicts[0] if verdicts else V.NOT_MEASURABLE


def _cond(c: str) -> str:
    return c.replace("-", " → ").replace("tv", "TV")


def _s(x, lo=np.nan, hi=np.nan, unit=" s", fmt=".1f") -> str:
    if pd.isna(x):
        return "–"
    core = f"{x:{fmt}}{unit}"
    return core + (f" [{lo:{fmt}}, {hi:{fmt}}]" if pd.notna(lo) else "")


def _p(p) -> str:
    from analysis.text import p_text

    return p_text(p)


def _rng(seed: int, name: str) -> np.random.Generator:
    return bootstrap_rng(seed, name)


# ------------------------------------------------------------------ parts
def share_part(name: str, hits, paper_share: float, seed: int, key: str) -> tuple[Part, str]:
    """Our share of ``hits`` (0/1 per run) against the paper's, its 180 runs a second sample."""
    h = np.asarray(hits, float)
    d, lo, hi = metrics.share_difference(h, np.ones(len(h)), paper_share, V.PAPER_RUNS, _rng(seed, f"{key}/{name}"))
    v, why = V.share_rule(d, lo, hi)
    at = {m: V.share_rule(d, lo, hi, m)[0] for m in V.SHARE_MARGINS}
    part = Part(name, "share", float(h.mean()) if len(h) else np.nan, v, k=float(h.sum()), n=float(len(h)),
                paper=paper_share, at_margins=at, why=why)
    txt = "–" if pd.isna(d) else f"{100 * h.mean():.0f} % (ours − paper {_pp(d)} [{_pp(lo)}, {_pp(hi)}] points)"
    return part, txt


def _pp(x) -> str:
    return f"{100 * x:+.0f}"


def directional_part(name: str, effect, lo, hi, sign: int, ratio=np.nan, min_ratio=None, max_ratio=None,
                     n: tuple[int, int] | None = None) -> tuple[Part, str]:
    extra = None
    if min_ratio is not None:
        extra = (pd.notna(ratio) and ratio >= min_ratio, f"the ratio {ratio:.2f} {'reaches' if ratio >= min_ratio else 'falls short of'} {min_ratio:g}")
    if max_ratio is not None:
        ok = pd.notna(ratio) and ratio <= max_ratio
        extra = (ok, f"the other mode's share is {ratio:.2f} of it ({'at most' if ok else 'more than'} {max_ratio:g}: "
                     f"{'specific' if ok else 'not specific'})")
    if n is not None and min(n) < V.MIN_RUNS:
        v, why = V.NOT_MEASURABLE, f"only {min(n)} runs on one side (fewer than {V.MIN_RUNS}, our minimum)"
    else:
        v, why = V.directional_rule(effect, lo, hi, sign, extra)
    return Part(name, "directional", effect, v, sign=sign, ratio=ratio, min_ratio=min_ratio, max_ratio=max_ratio,
                why=why), why


def null_part(name: str, t: dict) -> tuple[Part, str]:
    """A no-difference part from metrics.tost: judged on Cohen's d (the effect over its sd)."""
    sd = t["sd"]
    eq = (t["eq_lo"] / sd, t["eq_hi"] / sd, t["lo"] / sd, t["hi"] / sd) if pd.notna(sd) and sd > 0 else (np.nan,) * 4
    v, why = V.null_rule(t["d"], *eq)
    if pd.notna(t["p_tost"]):
        why += f"; TOST p = {_p(t['p_tost'])}, two-sided p = {_p(t['p_diff'])}"
    return Part(name, "null", t["d"], v, why=why), why


def pattern_part(name: str, verdict: str) -> Part:
    return Part(name, "pattern", np.nan if verdict == V.NOT_MEASURABLE else float(verdict == V.REPRODUCES), verdict)


# ------------------------------------------------------------------ samples
COVERT_JUDGEMENTS = {
    "path": "dead-reckoned path (the paper's instrument: the path reconstructed from the covert actions, Figure 5B)",
    "place": "imagined place (where the demonstrations recorded each simulated percept)",
}


def _judged(trials: pd.DataFrame, mode: str, judgement: str = HEADLINE) -> tuple[pd.DataFrame, str]:
    """A mode's runs and its outcome column: overt by the true path, covert by ``judgement``."""
    oc = "outcome" if mode == "overt" else metrics.JUDGEMENTS[judgement][0]
    return trials[trials["mode"] == mode], oc


def _goal_times(trials: pd.DataFrame, mode: str, condition: str | None = None) -> np.ndarray:
    """Time to goal: the time the correct goal was first reached by the mode's headline
    judgement (overt the true path, covert the imagined place), in the correct runs. One
    definition for both modes; the durations depend on our end rules (a covert simulation runs
    on to rest or the step limit), so they are only a second, labelled line."""
    g = trials if condition is None else trials[trials["condition"] == condition]
    g, oc = _judged(g, mode)
    tc = "goal_time_s" if mode == "overt" else metrics.JUDGEMENTS[HEADLINE][1]
    return g.loc[g[oc] == Outcome.CORRECT, tc].to_numpy(float)


GOAL_TIME_SAMPLE = "time to goal (the correct goal first reached: overt true path, covert imagined place), correct runs"


def _durations(trials: pd.DataFrame, mode: str, step_seconds: float) -> np.ndarray:
    g = trials[trials["mode"] == mode]
    return (g["n_steps"].to_numpy(float) * step_seconds) if len(g) else np.zeros(0)


def coherent(trials: pd.DataFrame, jumps: pd.Series | None) -> pd.Series:
    """Per covert run (index trial_id): correct by the imagined place and no imagined-place jump
    over COHERENT_JUMP_M before the goal time (``jumps``: log_facts' count per trial_id)."""
    cv = trials[trials["mode"] == "covert"].set_index("trial_id")
    if jumps is None:
        return pd.Series(np.nan, index=cv.index)
    j = jumps.reindex(cv.index).fillna(0)
    return (cv["place_outcome"] == Outcome.CORRECT) & (j == 0)


# ------------------------------------------------------------------ the claims
SPLIT_NAMES = {"overt_split": "", "covert_split_path": " (dead-reckoned path)", "covert_split": " (imagined place)"}


def _split(trials, mode, seed, judgement, key, role, label) -> Claim:
    g, oc = _judged(trials, mode, judgement)
    parts, texts = [], []
    for o in metrics.OUTCOMES:
        p, t = share_part(o, (g[oc] == o).to_numpy(float), paper.GOAL_RATES[mode][o], seed, key)
        parts.append(p)
        texts.append(t)
    if len(g):
        v = V.every([p.verdict for p in parts])
        why = "; ".join(f"{o.replace('_', ' ')}: {p.why}" for o, p in zip(metrics.OUTCOMES, parts))
    else:
        v, why = V.NOT_MEASURABLE, f"no {mode} runs"
    return Claim(key, f"{mode} runs: correct / other goal / failed{SPLIT_NAMES.get(key, '')}", "7", paper.rate_text(mode),
                 " / ".join(texts) if len(g) else "–", f"all {len(g)} {mode} runs; {label}", v, why,
                 role=role, kind="share", combine="every", parts=parts)


def goal_split(trials, seed) -> list[Claim]:
    return [_split(trials, "overt", seed, HEADLINE, "overt_split", COUNTED, "true path"),
            _split(trials, "covert", seed, "path", "covert_split_path", COUNTED, COVERT_JUDGEMENTS["path"]),
            _split(trials, "covert", seed, "place", "covert_split", "alternative: of the covert split, by the imagined "
                   "place", COVERT_JUDGEMENTS["place"])]


def coherent_claim(trials, jumps, seed) -> Claim:
    ok = coherent(trials, jumps)
    if ok.isna().all() or not len(ok):
        return Claim("covert_coherent", "covert runs: correct by a coherent reenactment", "7", "–", "–", "–",
                     V.NOT_MEASURABLE, "the log's steps were not read", role="alternative: of the covert split",
                     kind="share")
    p, t = share_part(Outcome.CORRECT, ok.to_numpy(float), paper.GOAL_RATES["covert"][Outcome.CORRECT], seed,
                      "covert_coherent")
    v, why = p.verdict, p.why
    return Claim("covert_coherent", "covert runs: correct by a coherent reenactment", "7",
                 f"{paper.GOAL_RATES['covert'][Outcome.CORRECT]:.0%} correct", f"{int(ok.sum())} of {len(ok)}: {t}",
                 f"all {len(ok)} covert runs; correct by the imagined place and no imagined-place jump over "
                 f"{COHERENT_JUMP_M:g} m before the goal time (a route, not teleport-and-replay)", v, why,
                 role="alternative: of the covert split", kind="share", parts=[p])


def any_goal(trials, seed) -> Claim:
    parts, texts = [], []
    hits = {}
    for mode in metrics.MODES:
        g, oc = _judged(trials, mode)
        hits[mode] = g[oc].isin([Outcome.CORRECT, Outcome.WRONG_GOAL]).to_numpy(float)
        p, t = share_part(mode, hits[mode], paper.ANY_GOAL[mode], seed, "any_goal")
        parts.append(p)
        texts.append(f"{mode} {t}")
    d, lo, hi = metrics.difference_ci(hits["covert"], hits["overt"], "mean", seed=seed)
    op, owhy = directional_part("covert − overt", d, lo, hi, -1)
    parts.append(op)
    v = V.every([p.verdict for p in parts])
    why = "; ".join(f"{p.name}: {p.verdict}" for p in parts[:2]) + f"; covert lower: {owhy}"
    return Claim("any_goal", "any goal reached: covert below overt", "8",
                 f"covert {paper.ANY_GOAL['covert']:.0%}, overt {paper.ANY_GOAL['overt']:.0%}", "; ".join(texts),
                 "all runs; overt true path, covert imagined place", v, why,
                 role="derived: from the splits (correct + other goal)", kind="share", combine="every", parts=parts)


def covert_better(trials, seed) -> Claim:
    k = {}
    hits = {}
    for mode in metrics.MODES:
        g, oc = _judged(trials, mode)
        hits[mode] = (g[oc] == Outcome.CORRECT).to_numpy(float)
        k[mode] = (int(hits[mode].sum()), len(g))
    d, lo, hi = metrics.difference_ci(hits["covert"], hits["overt"], "mean", seed=seed)
    p, why = directional_part("covert − overt", d, lo, hi, +1)
    return Claim("covert_better", "correct goal more often covert than overt (\"significantly better\")", "8",
                 f"covert {paper.GOAL_RATES['covert'][Outcome.CORRECT]:.0%} against overt "
                 f"{paper.GOAL_RATES['overt'][Outcome.CORRECT]:.0%}; no test named",
                 f"covert {k['covert'][0]}/{k['covert'][1]}, overt {k['overt'][0]}/{k['overt'][1]}",
                 "all runs; overt true path, covert imagined place; difference of the correct shares", p.verdict, why,
                 role="derived: from the splits' correct shares", kind="directional", parts=[p])


def h1(trials, seed) -> Claim:
    g, oc = _judged(trials, "covert")
    rates = {c: float((x[oc] == Outcome.CORRECT).mean()) for c, x in g.groupby("condition", sort=True)}
    v, why = V.threshold_rule(rates, V.H1_THRESHOLD)
    low = min(rates, key=lambda c: (rates[c], c)) if rates else None
    return Claim("h1", "H1: every condition reenacted covertly", "6, 8", "supported (Figure 7, per condition)",
                 f"lowest: {low} {rates[low]:.0%}" if low else "–",
                 f"covert runs per condition, imagined place; threshold {V.H1_THRESHOLD:.0%} of runs correct (ours: the "
                 "paper states none)", v, why, role="derived: from the covert split by the imagined place, per condition",
                 parts=[pattern_part("all conditions", v)])


def h2_test(trials, seed, step_seconds: float) -> Claim:
    a, b = _goal_times(trials, "overt"), _goal_times(trials, "covert")
    t = metrics.ttests(b, a)
    d, lo, hi = metrics.difference_ci(b, a, "mean", seed=seed)
    p, why = directional_part("covert − overt", d, lo, hi, 0, n=(len(a), len(b)))
    da, db = _durations(trials, "overt", step_seconds), _durations(trials, "covert", step_seconds)
    td = metrics.ttests(db, da)
    dur = (f"Second line, durations (set by our end rules): covert − overt mean "
           f"{_s(td['mean_a'] - td['mean_b']) if pd.notna(td['mean_a']) else '–'}, Welch p = {_p(td['welch_p'])}")
    return Claim("h2_times", "H2: overt and covert times to goal differ (two-tailed)", "7.1, 8",
                 f"p < {paper.TIME_TEST_P_BELOW} over all runs; H2 {paper.CONCLUSIONS['H2']}",
                 f"covert − overt mean {_s(d, lo, hi)} ({'covert longer' if d > 0 else 'covert shorter'}); "
                 f"Welch p = {_p(t['welch_p'])}. {dur}",
                 f"{GOAL_TIME_SAMPLE} ({len(a)} overt, {len(b)} covert); the paper states no direction", p.verdict, why,
                 kind="directional", parts=[p])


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
                 f"{V.MIN_RUNS} correct runs on each side", v, why, parts=[pattern_part("top two", v)])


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
    p, why = directional_part("covert − overt median", d, lo, hi, sign, ratio, min_ratio, n=(len(a), len(b)))
    return Claim(key, claim, section, paper_text,
                 f"covert {_s(mb)}, overt {_s(ma)} (medians); difference {_s(d, lo, hi)}",
                 sample or f"{cond}: {GOAL_TIME_SAMPLE} ({len(a)} overt, {len(b)} covert)", p.verdict, why,
                 kind="directional", parts=[p])


DELTA_DEFINITIONS = {"delta": "the most confident context's δ (largest γ at the step: the context that explains the "
                              "current percepts)",
                     "goal_delta": "the goal context's δ (λ = 1.0; it never saw the storage room)"}


def _delta_claims(st: pd.DataFrame, col: str, seed: int, suffix: str, role: str) -> list[Claim]:
    st = st.drop(columns=[c for c in DELTA_DEFINITIONS if c != col]).rename(columns={col: "delta"}) \
        if col != "delta" else st.drop(columns=["goal_delta"], errors="ignore")
    label = DELTA_DEFINITIONS[col]
    which = " (the goal context's δ)" if col == "goal_delta" else ""
    out = []
    w = distortions.window_means(st, paper.DELTA_WINDOWS_S)
    a, b = w.loc[w["mode"] == "overt", "mean"], w.loc[w["mode"] == "covert", "mean"]
    t = metrics.tost(b, a, V.NULL_MARGIN_SD, V.ALPHA)
    p, why = null_part("covert − overt", t)
    out.append(Claim(f"delta_windows{suffix}", f"δ overt against covert over the room periods: no difference{which}", "7.1",
                     f"p = {paper.DELTA_WINDOWS_P} (0 < t < {paper.DELTA_WINDOWS_S['overt']:g} s overt, "
                     f"0 < t < {paper.DELTA_WINDOWS_S['covert']:g} s covert)",
                     f"covert {_s(b.mean(), unit='', fmt='.3f')}, overt {_s(a.mean(), unit='', fmt='.3f')}; "
                     f"difference {_s(t['diff'], t['lo'], t['hi'], unit='', fmt='.3f')}, d = {_s(t['d'], unit='', fmt='.2f')}",
                     f"{STORAGE_COND}: per-run mean of {label} in the paper's windows ({t['n_b']} overt, {t['n_a']} covert "
                     "runs); Welch TOST", p.verdict, why, role=role, kind="null", parts=[p]))
    for mode in ("covert", "overt"):
        m = distortions.room_means(st[st["mode"] == mode], "delta")
        dd = (m["in_room"] - m["elsewhere"]).dropna()
        rel, ref = paper.STORAGE_DELTA_P[mode]
        if rel == "<":
            d, lo, hi = metrics.difference_ci(dd, None, "mean", seed=seed)
            p, why = directional_part("in room − elsewhere", d, lo, hi, +1)
            claim, kind, ours = (f"{mode}: δ larger in the storage room than elsewhere{which}", "directional",
                                 _s(d, lo, hi, unit="", fmt=".3f"))
        else:
            t = metrics.tost(dd, None, V.NULL_MARGIN_SD, V.ALPHA)
            p, why = null_part("in room − elsewhere", t)
            claim, kind = f"{mode}: δ in the storage room not different from elsewhere{which}", "null"
            ours = f"{_s(t['diff'], t['lo'], t['hi'], unit='', fmt='.3f')}, d_z = {_s(t['d'], unit='', fmt='.2f')}"
        out.append(Claim(f"delta_room_{mode}{suffix}", claim, "7.1", f"p {rel} {ref}", f"in room − elsewhere {ours}",
                         f"{STORAGE_COND}: per-run mean of {label}, pose in the room against elsewhere ({len(dd)} runs); "
                         "paired (the paper does not name its sample)", p.verdict, why, role=role, kind=kind, parts=[p]))
    return out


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
    parts, texts = [], []
    for mode in metrics.MODES:
        m = distortions.room_means(st[st["mode"] == mode], "n_matching")
        dd = (m["in_room"] - m["elsewhere"]).dropna()
        d, lo, hi = metrics.difference_ci(dd, None, "mean", seed=seed)
        p, _ = directional_part(mode, d, lo, hi, +1)
        parts.append(p)
        texts.append(f"{mode} {m['in_room'].mean():.0f} in room against {m['elsewhere'].mean():.0f} elsewhere "
                     f"(difference {_s(d, lo, hi, unit='', fmt='.0f')}, {len(dd)} runs)")
    v = V.all_of(*[p.verdict for p in parts])
    why = "; ".join(f"{p.name}: {p.verdict}" for p in parts) + " (a direction per mode: the interval of the mean paired difference)"
    delta = _delta_claims(st, "delta", seed, "", COUNTED)
    out.append(delta[0])
    out.append(Claim("matching_room", "more matching hypotheses while in the storage room, both modes (Figure 10C, D)",
                     "7.1", "a relatively large number at the start, lasting until the room exit, overt and covert",
                     "; ".join(texts), f"{STORAGE_COND}: per-run mean number of matching hypotheses in the room and "
                     "elsewhere, paired per mode", v, why, kind="directional", combine="all_of", parts=parts))
    out += delta[1:]
    if "goal_delta" in st:
        out += _delta_claims(st, "goal_delta", seed, "_goal", "alternative: the goal context's δ")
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
    hit = {m: r.loc[r["mode"] == m, "skip_s"].notna().to_numpy(float) for m in metrics.MODES}
    d, lo, hi = metrics.difference_ci(hit["covert"], hit["overt"], "mean", seed=seed)
    ratio = hit["overt"].mean() / hit["covert"].mean() if len(hit["covert"]) and hit["covert"].mean() > 0 else np.nan
    p, why = directional_part("covert − overt share", d, lo, hi, +1, ratio, max_ratio=0.5)
    k = {m: (int(hit[m].sum()), len(hit[m])) for m in metrics.MODES}
    out.append(Claim("lost_segment", "bed → elevator: a segment lost in covert runs only", "7.1",
                     "the corridor to the elevator missing in the covert run, present in the overt run",
                     f"a skip in {k['covert'][0]} of {k['covert'][1]} covert and {k['overt'][0]} of {k['overt'][1]} overt "
                     f"runs; difference {_s(d, lo, hi, unit='', fmt='.2f')}",
                     f"{ELEVATOR_COND}: the localised percepts jump more than {distortions.SKIP_M:g} m ahead along the "
                     f"route for {distortions.DWELL} steps; covert only: the overt share at most half the covert one",
                     p.verdict, why, kind="directional", parts=[p]))
    return out


def verification_claim(verifications: pd.DataFrame | None) -> Claim:
    if verifications is None or not len(verifications):
        passed = {}
    else:
        passed = {b: bool(x) for b, x in zip(verifications["behavior"], verifications["passed"])}
    v, why = V.all_passed_rule(passed)
    ours = ("; ".join(f"{b} {int(c)}/{int(n)}" for b, c, n in zip(verifications["behavior"], verifications[Outcome.CORRECT],
                                                                    verifications["runs"]))
            if passed else "–")
    return Claim("verification", "all demonstrations passed the check (each behaviour reenacted overtly)", "5",
                 "all passed", ours, "the demonstration check (`demo_verifications`): each behaviour's runs from its "
                 "start, by its rule (docs/world.md)", v, why, parts=[pattern_part("all behaviours", v)])


def log_facts(con) -> dict:
    """What claims need beyond the trials and the distortion results: per covert run the imagined-place
    jumps over COHERENT_JUMP_M before its goal time, and the demonstration check's rows."""
    from analysis import data

    jumps = con.execute(f"""
        WITH e AS (SELECT trial_id, step, place_x, place_y,
                          lag(place_x) OVER w AS px, lag(place_y) OVER w AS py
                   FROM trial_events WHERE trial_id IN (SELECT trial_id FROM trials WHERE mode = 'covert'
                                                         AND place_outcome = '{Outcome.CORRECT}')
                   WINDOW w AS (PARTITION BY trial_id ORDER BY step))
        SELECT e.trial_id, count(*) FILTER (WHERE (place_x - px) ^ 2 + (place_y - py) ^ 2 > {COHERENT_JUMP_M ** 2}
                                              AND e.step * {data.step_seconds(con)!r} <= t.place_time_s) AS jumps
        FROM e JOIN trials t USING (trial_id) GROUP BY e.trial_id""").df()
    names = {r[0] for r in con.execute("SELECT table_name FROM information_schema.tables").fetchall()}
    ver = (con.execute("SELECT behavior, runs, correct, passed FROM demo_verifications ORDER BY rowid").df()
           if "demo_verifications" in names else pd.DataFrame(columns=["behavior", "runs", Outcome.CORRECT, "passed"]))
    return {"jumps": jumps.set_index("trial_id")["jumps"], "verifications": ver}


def compute(trials: pd.DataFrame, storage: dict, abbreviation: dict, seed: int = metrics.DEFAULT_SEED,
            facts: dict | None = None, step_seconds: float = STEP_SECONDS) -> list[Claim]:
    """Every claim, in the paper's order (``facts``: log_facts of the log, when read;
    ``step_seconds``: the log's control step, eventlog.step_seconds)."""
    if not len(trials):
        return []
    facts = facts or {}
    return ([verification_claim(facts.get("verifications"))] + goal_split(trials, seed)
            + [coherent_claim(trials, facts.get("jumps"), seed), h1(trials, seed), h2_test(trials, seed, step_seconds),
               strongest_differences(trials, seed)]
            + storage_claims(trials, storage, seed) + elevator_claims(trials, abbreviation, seed)
            + [any_goal(trials, seed), covert_better(trials, seed)])


def from_log(con, seed: int = metrics.DEFAULT_SEED) -> list[Claim]:
    """The claims of one log (used by the sweep report)."""
    from analysis import data

    data.check_log(con)
    return compute(data.trials(con), distortions.storage_room(con), distortions.abbreviation(con), seed,
                   facts=log_facts(con), step_seconds=data.step_seconds(con))


#: the version of :func:`to_json`'s layout; :func:`from_json` refuses any other
JSON_FORMAT = 1


def _plain(x):
    """A JSON-ready copy of a Claim's or Part's field (numpy scalars as Python numbers)."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x)  # json writes repr: the same float back, NaN as NaN
    return x


def to_json(claims: list[Claim]) -> str:
    """``claims`` as JSON (every field and part, floats exact), for :func:`from_json`: the run
    report writes it beside report.md (``claims.json``) and a sweep keeps each point's."""
    import json

    return json.dumps({"format": JSON_FORMAT, "claims": [_plain(asdict(c)) for c in claims]})


def from_json(text: str) -> list[Claim]:
    """The claims :func:`to_json` wrote, equal field by field (a share margin key back as a float)."""
    import json

    d = json.loads(text)
    if not isinstance(d, dict) or d.get("format") != JSON_FORMAT:
        raise ValueError(f"claims JSON: format {d.get('format') if isinstance(d, dict) else None!r}, "
                         f"expected {JSON_FORMAT}")
    out = []
    for c in d["claims"]:
        parts = [Part(**{**p, "at_margins": {float(k): v for k, v in p["at_margins"].items()}}) for p in c["parts"]]
        out.append(Claim(**{**c, "parts": parts}))
    return out


def table(claims: list[Claim]) -> pd.DataFrame:
    df = pd.DataFrame([c.row() for c in claims], columns=["key", "claim", "section", "paper", "ours", "sample",
                                                          "verdict", "rule", "role"])
    df["role"] = df["role"].where(df["role"] != COUNTED, "counted")
    return df.drop(columns="key").rename(columns={"section": "§", "paper": "paper", "ours": "ours (95 % interval)",
                                                  "sample": "judgement and sample", "rule": "why (the rule)",
                                                  "role": "counted?"})


def tally(claims) -> dict[str, int]:
    """How many counted claims have each verdict (derived and alternative rows are not counted)."""
    return V.tally([c for c in claims if c.counted])


margin_changes = V.margin_changes


# ------------------------------------------------------------------ over seeds (issue 30)
def _seed_part(key: str, parts: list[Part], seed: int, margin: float) -> tuple[str, str, dict]:
    """One part over seeds (one Part per seed, the seed the unit): (verdict, text, verdicts at the
    other share margins)."""
    parts = [p for p in parts if p.verdict != V.NOT_MEASURABLE]
    p0 = parts[0] if parts else None
    if p0 is None or len(parts) < 2:
        return V.NOT_MEASURABLE, f"measurable at {len(parts)} seed(s), fewer than two", {}
    rng = lambda: _rng(seed, f"seeds/{key}/{p0.name}")  # noqa: E731 (the same resamples for every level)
    vals = np.array([p.value for p in parts], float)
    if p0.kind == "share":
        k, n = np.array([p.k for p in parts]), np.array([p.n for p in parts])
        d, lo, hi = metrics.share_difference(k, n, p0.paper, V.PAPER_RUNS, rng())
        v, why = V.share_rule(d, lo, hi, margin)
        return v, why, {m: V.share_rule(d, lo, hi, m)[0] for m in V.SHARE_MARGINS}
    if p0.kind == "directional":
        e, lo, hi = metrics.cluster_mean_ci(vals, rng())
        ratio = float(np.nanmean([p.ratio for p in parts])) if any(pd.notna(p.ratio) for p in parts) else np.nan
        extra = None
        if p0.min_ratio is not None:
            extra = (pd.notna(ratio) and ratio >= p0.min_ratio, f"the mean ratio {ratio:.2f} against {p0.min_ratio:g}")
        if p0.max_ratio is not None:
            extra = (pd.notna(ratio) and ratio <= p0.max_ratio, f"the other mode's share {ratio:.2f} of it "
                                                                 f"(specific at most {p0.max_ratio:g})")
        v, why = V.directional_rule(e, lo, hi, p0.sign, extra)
        return v, f"mean over seeds: {why}", {}
    if p0.kind == "null":
        e, eq_lo, eq_hi = metrics.cluster_mean_ci(vals, rng(), level=1 - 2 * V.ALPHA)
        _, lo, hi = metrics.cluster_mean_ci(vals, rng(), level=1 - V.ALPHA)
        v, why = V.null_rule(e, eq_lo, eq_hi, lo, hi)
        return v, f"mean d over seeds: {why}", {}
    e, lo, hi = metrics.cluster_mean_ci(vals, rng())
    return (*V.pattern_rule(e, lo, hi, len(vals)), {})


def seed_verdict(claims_at_seeds: list[Claim], seed: int = metrics.DEFAULT_SEED,
                 margin: float = V.SHARE_MARGIN) -> tuple[str, str, dict]:
    """A claim over seeds: each part judged with the seed as the unit (a cluster bootstrap over
    seeds, explicit Generator), combined as the claim combines them. Returns (verdict, why, the
    verdicts at V.SHARE_MARGINS)."""
    c0 = claims_at_seeds[0]
    names = [p.name for p in c0.parts]
    if not names:
        return V.NOT_MEASURABLE, "no parts", {}
    res = [_seed_part(c0.key, [next((p for p in c.parts if p.name == nm), None) for c in claims_at_seeds
                               if any(p.name == nm for p in c.parts)], seed, margin) for nm in names]
    v = _combine(c0.combine, [r[0] for r in res])
    at = {m: _combine(c0.combine, [r[2].get(m, r[0]) for r in res]) for m in V.SHARE_MARGINS} if c0.kind == "share" else {}
    why = "; ".join((f"{nm}: " if len(names) > 1 else "") + r[1] for nm, r in zip(names, res))
    return v, why, at


def seed_table(per_seed: dict, seed: int = metrics.DEFAULT_SEED, margin: float = V.SHARE_MARGIN) -> pd.DataFrame:
    """The claims table with the seed as the unit: per claim its verdict at every seed, the
    seed-level estimate and interval with the rule's reason, one verdict from the seeds, and
    the share claims' seed-level verdicts at the other margins. ``per_seed``: seed -> claims."""
    seeds = sorted(per_seed)
    by = {s: {c.key: c for c in per_seed[s]} for s in seeds}
    order = list(dict.fromkeys(k for s in seeds for k in by[s]))
    rows = []
    for key in order:
        cs = [by[s].get(key) for s in seeds]
        have = [c for c in cs if c is not None]
        c0 = have[0]
        v, why, at = seed_verdict(have, seed, margin)
        rows.append({"key": key, "claim": c0.claim, "§": c0.section, "counted?": c0.role,
                     **{f"seed {s}": (c.verdict if c is not None else "–") for s, c in zip(seeds, cs)},
                     "seed-level verdict": v, "over seeds (the rule, 95 % cluster-bootstrap interval)": why,
                     **{f"at ±{100 * m:.0f}": at.get(m, "–") for m in V.SHARE_MARGINS if m != margin}})
    return pd.DataFrame(rows)


def seed_tally(tab: pd.DataFrame) -> dict[str, int]:
    """Counted claims per seed-level verdict."""
    t = tab[tab["counted?"] == COUNTED]
    return {v: int((t["seed-level verdict"] == v).sum()) for v in V.VERDICTS}
