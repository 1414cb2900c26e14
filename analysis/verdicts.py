"""Verdicts on the paper's hypotheses, the summary and the "differences from the paper"
section: statements computed from the results.

The verdict functions are small and pure (tables in, (verdict, reason) out) so that they can
be tested on hand-made tables. H2 is judged by the paper's own test (a two-tailed t-test of
overt against covert times at the paper's level). For H1 the paper gives no numeric rule;
the rule used here is ours and is named as ours wherever it is reported.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from analysis import metrics, paper
from analysis.text import JUDGEMENT_LABELS, p_text, pct, pct_ci
from psl_repro.outcomes import Outcome

#: The judgement closest to the paper's method (Section 7): the paper identified each covert
#: run's goal by eye from plots of its simulated sensory-motor patterns. A reader of such a
#: plot recognises the places the percepts belong to; the imagined place puts each percept
#: where the demonstrations recorded it. The dead-reckoned path ignores the percepts, and the
#: sensory classifier only looks for goal percepts, not for the route that leads there.
CLOSEST_METHOD = "place"
CLOSEST_METHOD_WHY = (
    "the paper identified each covert run's goal by eye from plots of its simulated sensory-motor "
    "patterns (Section 7); a reader of such a plot recognises where the percepts belong, and the imagined "
    "place puts every generated percept exactly where a demonstration recorded it. The dead-reckoned path "
    "ignores the percepts altogether, and the sensory classifier only asks whether a goal's percepts "
    "appear, not whether the simulation travelled there")


# ------------------------------------------------------------------ pure verdicts
REPRODUCES, PARTLY, NOT_SHOWN, DOES_NOT, NOT_MEASURABLE = (
    "reproduces", "partly", "not shown", "does not", "not measurable")
VERDICTS = (REPRODUCES, PARTLY, NOT_SHOWN, DOES_NOT, NOT_MEASURABLE)

#: Equivalence margin of a share (ours): a published share reproduces when the whole 95 %
#: interval of ours minus the paper's, the paper's 180 runs a second sample, lies within ± this.
#: ±10 points is about the paper's own 95 % half-width for 65 % of 180 runs (±7) plus ours;
#: the report also shows the verdicts at SHARE_MARGINS.
SHARE_MARGIN = 0.10
SHARE_MARGINS = (0.05, 0.10, 0.15)
#: The paper's runs per mode (Section 7: 9 conditions × 20 runs), its shares' sample size.
PAPER_RUNS = paper.REPETITIONS * paper.N_CONDITIONS
#: Equivalence margin of a null claim (ours), in standard deviations (Cohen's d, or d_z for
#: paired data): a "no difference" reproduces only when TOST shows the effect within ± this.
NULL_MARGIN_SD = 0.5
#: Our threshold for H1 (the paper states none): a condition counts as reenacted when at least
#: this share of its covert runs reaches the correct goal.
H1_THRESHOLD = 0.5
#: The level of every test and interval (ours where the paper gives none).
ALPHA = 0.05
#: Issue 16's target for the storage prolongation: the covert exit at least this many times
#: the overt one (the paper: 17.5 s against 4.0 s, Section 7.1).
PROLONGATION_RATIO = 2.0
#: Fewest runs on a side for comparing two modes' times (ours): a median of fewer is no sample.
MIN_RUNS = 5
#: A pattern claim (every condition, the two largest differences, every behaviour verified) is
#: judged over seeds by the share of seeds at which it holds: it reproduces when the cluster
#: bootstrap interval of that share lies above this, does not when below.
SEED_MAJORITY = 0.5

RULE_TEXT = {
    "share": (f"a share: ours − the paper's (its {PAPER_RUNS} runs a second sample), reproduces when the whole "
              f"95 % interval lies within ±{100 * SHARE_MARGIN:.0f} points, does not when it lies wholly beyond, "
              "else not shown"),
    "directional": ("a direction: reproduces when the 95 % interval of the effect lies wholly on the paper's side "
                    "of 0, does not when wholly on the other side, else not shown"),
    "null": (f"no difference: reproduces when TOST shows equivalence within ±{NULL_MARGIN_SD:g} sd at "
             f"{ALPHA:g} (the {100 * (1 - 2 * ALPHA):.0f} % interval inside the margin); does not when the "
             f"{100 * (1 - ALPHA):.0f} % interval excludes 0 and equivalence fails; p ≥ {ALPHA:g} alone is not shown"),
    "pattern": (f"a pattern over seeds: reproduces when the 95 % interval of the share of seeds at which it holds "
                f"lies above {SEED_MAJORITY:.0%}, does not when below, else not shown"),
}


def _sign(x) -> int:
    return 0 if pd.isna(x) or x == 0 else (1 if x > 0 else -1)


def _pp(x) -> str:
    return f"{100 * x:+.0f}"


def share_rule(diff: float, lo: float, hi: float, margin: float = SHARE_MARGIN) -> tuple[str, str]:
    """A published share against ours: ``diff`` = ours − the paper's with its 95 % interval
    (lo, hi), the paper's runs a second sample (metrics.share_difference).

    Reproduces when the whole interval lies within ± ``margin``; does not when it lies wholly
    beyond it (the two differ by more than the margin); not shown otherwise."""
    if pd.isna(diff) or pd.isna(lo) or pd.isna(hi):
        return NOT_MEASURABLE, "no interval"
    d = f"ours − paper {_pp(diff)} points [{_pp(lo)}, {_pp(hi)}]"
    m = f"±{100 * margin:.0f}"
    if -margin <= lo and hi <= margin:
        return REPRODUCES, f"{d}: within {m}"
    if lo > margin or hi < -margin:
        return DOES_NOT, f"{d}: wholly beyond {m}"
    return NOT_SHOWN, f"{d}: reaches past {m}"


def every(verdicts) -> str:
    """Parts of one claim that must all hold (a split's shares): reproduces when every part
    does, does not when any does not, not measurable when any is, else not shown."""
    v = list(verdicts)
    if not v or NOT_MEASURABLE in v:
        return NOT_MEASURABLE
    if DOES_NOT in v:
        return DOES_NOT
    return REPRODUCES if all(x == REPRODUCES for x in v) else NOT_SHOWN


def split_rule(parts: dict[str, tuple[float, float, float]], margin: float = SHARE_MARGIN) -> tuple[str, str]:
    """A split of runs into outcomes (correct / other goal / failed, Section 7): ``parts`` maps
    each outcome to (ours − paper's, lo, hi); ``share_rule`` on each, combined by ``every``."""
    if not parts:
        return NOT_MEASURABLE, "no runs"
    each = {o: share_rule(*x, margin=margin) for o, x in parts.items()}
    return every(v for v, _ in each.values()), "; ".join(f"{o.replace('_', ' ')}: {w}" for o, (_, w) in each.items())


def directional_rule(effect: float, lo: float, hi: float, paper_sign: int,
                     extra: tuple[bool, str] | None = None) -> tuple[str, str]:
    """A direction (a difference, an ordering of times): ``effect`` with its 95 % interval.

    ``paper_sign``: +1, -1, or 0 when the paper states a difference but no direction (then
    either side counts). Reproduces when the interval lies wholly on the paper's side of 0 (and
    ``extra``, a further condition (holds, text), holds: partly when it does not); does not when
    it lies wholly on the other side; not shown when it reaches 0."""
    if pd.isna(effect) or pd.isna(lo) or pd.isna(hi):
        return NOT_MEASURABLE, "too few runs for an interval"
    e = f"effect {effect:+.3g} [{lo:+.3g}, {hi:+.3g}]"
    clear = _sign(lo) == _sign(hi) != 0
    if clear and (paper_sign == 0 or _sign(lo) == paper_sign):
        if extra is not None and not extra[0]:
            return PARTLY, f"{e}: the paper's direction, but {extra[1]}"
        return REPRODUCES, f"{e}: excludes 0" + (" on the paper's side" if paper_sign else "") + (
            f", and {extra[1]}" if extra is not None else "")
    if clear:
        return DOES_NOT, f"{e}: runs the other way"
    return NOT_SHOWN, f"{e}: reaches 0"


def null_rule(effect: float, eq_lo: float, eq_hi: float, lo: float, hi: float,
              margin: float = NULL_MARGIN_SD, unit: str = "sd") -> tuple[str, str]:
    """A claim of no difference (Section 7.1: p = 0.24, p = 0.14), by equivalence.

    ``effect`` with its 1 − 2α interval (eq_lo, eq_hi; TOST at α is this interval inside ±
    ``margin``) and its 1 − α interval (lo, hi). Reproduces when equivalent; does not when the
    1 − α interval excludes 0 and equivalence fails; not shown otherwise (absence of evidence)."""
    if any(pd.isna(x) for x in (effect, eq_lo, eq_hi, lo, hi)):
        return NOT_MEASURABLE, "too few runs for the test"
    e = f"effect {effect:+.2g} {unit}, {100 * (1 - 2 * ALPHA):.0f} % interval [{eq_lo:+.2g}, {eq_hi:+.2g}]"
    if -margin < eq_lo and eq_hi < margin:
        return REPRODUCES, f"{e}: equivalent within ±{margin:g} {unit} (TOST p < {ALPHA:g})"
    if _sign(lo) == _sign(hi) != 0:
        return DOES_NOT, f"{e}: not equivalent, and the {100 * (1 - ALPHA):.0f} % interval excludes 0"
    return NOT_SHOWN, f"{e}: neither equivalent within ±{margin:g} {unit} nor different"


def pattern_rule(share: float, lo: float, hi: float, n: int) -> tuple[str, str]:
    """A claim judged at each seed by its own rule, over seeds: ``share`` of the ``n`` seeds at
    which it holds, with its cluster-bootstrap interval."""
    if n < 2 or pd.isna(lo):
        return NOT_MEASURABLE, "fewer than two seeds"
    s = f"holds at {share * n:.0f} of {n} seeds [{100 * lo:.0f} %, {100 * hi:.0f} %]"
    if lo > SEED_MAJORITY:
        return REPRODUCES, f"{s}: above {SEED_MAJORITY:.0%}"
    if hi < SEED_MAJORITY:
        return DOES_NOT, f"{s}: below {SEED_MAJORITY:.0%}"
    return NOT_SHOWN, f"{s}: reaches {SEED_MAJORITY:.0%}"


def threshold_rule(rates: dict[str, float], threshold: float = H1_THRESHOLD) -> tuple[str, str]:
    """Every group's rate at or above ``threshold`` (H1 per condition; the threshold is ours).

    Reproduces when all groups reach it, partly when some do, does not when none does."""
    r = {k: v for k, v in rates.items() if pd.notna(v)}
    if not r:
        return NOT_MEASURABLE, "no groups"
    low = sorted(k for k, v in r.items() if v < threshold)
    if not low:
        return REPRODUCES, f"all {len(r)} at or above {threshold:.0%} (our threshold)"
    if len(low) < len(r):
        return PARTLY, f"{len(r) - len(low)} of {len(r)} at or above {threshold:.0%} (our threshold); below: {', '.join(low)}"
    return DOES_NOT, f"none of {len(r)} reaches {threshold:.0%} (our threshold)"


def top_differences_rule(diffs: dict[str, float], expected: dict[str, int]) -> tuple[str, str]:
    """The conditions with the largest |covert - overt| time difference (Section 7.1: storage → TV
    covert longer, bed → elevator covert shorter). Reproduces: the top len(expected) conditions
    are the expected ones, each with its sign; partly: some are; does not: none."""
    d = {k: v for k, v in diffs.items() if pd.notna(v)}
    if len(d) < len(expected):
        return NOT_MEASURABLE, "too few conditions with times in both modes"
    top = sorted(d, key=lambda k: (-abs(d[k]), k))[:len(expected)]
    hit = [k for k in expected if k in top and _sign(d[k]) == expected[k]]
    desc = ", ".join(f"{k} {d[k]:+.1f} s" for k in top)
    if len(hit) == len(expected):
        return REPRODUCES, f"largest: {desc}"
    if hit:
        return PARTLY, f"largest: {desc}; as the paper: {', '.join(hit)}"
    return DOES_NOT, f"largest: {desc}"


def all_passed_rule(passed: dict[str, bool]) -> tuple[str, str]:
    """Section 5: every behaviour's demonstrations passed the check. Reproduces when all pass,
    partly when some do, does not when none does."""
    if not passed:
        return NOT_MEASURABLE, "the log holds no demonstration check"
    bad = sorted(k for k, v in passed.items() if not v)
    if not bad:
        return REPRODUCES, f"all {len(passed)} behaviours passed"
    if len(bad) < len(passed):
        return PARTLY, f"{len(passed) - len(bad)} of {len(passed)} passed; failed: {', '.join(bad)}"
    return DOES_NOT, f"none of {len(passed)} passed"


def all_of(*verdicts: str) -> str:
    """A claim made of parts that are each a fact (both modes): reproduces when every part does,
    does not when every part does not, partly when some part reproduces, else not shown."""
    v = [x for x in verdicts if x != NOT_MEASURABLE]
    if not v:
        return NOT_MEASURABLE
    if all(x == REPRODUCES for x in v) and len(v) == len(verdicts):
        return REPRODUCES
    if all(x == DOES_NOT for x in v):
        return DOES_NOT
    return PARTLY if REPRODUCES in v else NOT_SHOWN


# ------------------------------------------------------------------ hypotheses
def h1_verdict(covert_by_condition: pd.DataFrame, n_conditions: int = paper.N_CONDITIONS,
               threshold: float = H1_THRESHOLD) -> tuple[str, str]:
    """H1 from covert goal rates per condition (columns condition, n, correct as a fraction).

    Our criterion (the paper states none, Section 6): a condition is reenacted when at least
    ``threshold`` of its covert runs reach the correct goal; H1 holds when every condition is.
    """
    g = covert_by_condition[covert_by_condition["n"] > 0]
    if not len(g):
        return "not testable", "the log holds no covert runs"
    done = g[g[Outcome.CORRECT] >= threshold]
    k, n = len(done), len(g)
    weakest = g.sort_values([Outcome.CORRECT, "condition"]).iloc[0]
    detail = (f"{k} of {n} conditions reach the correct goal in at least {threshold:.0%} of their covert runs (our "
              f"threshold); the weakest is {weakest['condition']} with {pct(weakest[Outcome.CORRECT])} of {int(weakest['n'])} runs")
    if k < n:
        missing = ", ".join(sorted(set(g["condition"]) - set(done["condition"])))
        return f"does not hold in {n - k} of {n} conditions", f"{detail}; below the threshold: {missing}"
    if n < n_conditions:
        return f"holds in the {n} conditions run (the paper has {n_conditions})", detail
    return f"holds: all {n} conditions reenacted", detail


def h2_verdict(test: dict, level: float = paper.TIME_TEST_P_BELOW) -> tuple[str, str]:
    """H2 from the two-tailed t-tests of overt (a) against covert (b) times (metrics.ttests
    output), by the paper's test: H2 is rejected when the times differ at the paper's level."""
    ps, pw = test.get("student_p", np.nan), test.get("welch_p", np.nan)
    if pd.isna(ps) or pd.isna(pw):
        return "not testable", "fewer than two runs on a side"
    way = "covert longer" if test["mean_b"] > test["mean_a"] else "covert shorter"
    means = (f"overt {test['mean_a']:.1f} s (n = {test['n_a']}), covert {test['mean_b']:.1f} s "
             f"(n = {test['n_b']}), {way}; Student p = {p_text(ps)}, Welch p = {p_text(pw)}")
    if ps < level and pw < level:
        return f"rejected, as in the paper (p < {level} by both tests)", means
    if ps >= ALPHA and pw >= ALPHA:
        return f"not rejected (unlike the paper): no difference at the {100 * ALPHA:g} % level", means
    return f"undecided: p between {level} and {ALPHA} by at least one test", means


def closest_split(splits: dict[str, dict[str, float]], reference: dict[str, float]) -> tuple[str | None, dict[str, float]]:
    """The judgement whose correct / other / failed split lies nearest the reference (sum of
    absolute differences), and every judgement's distance."""
    dist = {k: metrics.distance_to(v, reference) for k, v in splits.items()
            if all(pd.notna(v.get(o)) for o in metrics.OUTCOMES)}
    return (min(dist, key=lambda k: (dist[k], k)) if dist else None), dist


# ------------------------------------------------------------------ from the results
def _mode_row(df, mode):
    g = df[df["mode"] == mode]
    return g.iloc[0] if len(g) else None


def covert_splits(r: Results) -> dict[str, pd.Series]:
    return {j: row for j, df in r.judged.items() if (row := _mode_row(df, "covert")) is not None}


def _headline(name: str, per_judgement: dict[str, tuple[str, str]], method: str) -> tuple[str, str, str]:
    """The verdict of the judgement closest to the paper's method, the others after it."""
    if CLOSEST_METHOD not in per_judgement:
        return name, "not testable", "the log holds no trials"
    v, why = per_judgement[CLOSEST_METHOD]
    others = "; ".join(f"by the {JUDGEMENT_LABELS[j]}: {per_judgement[j][0]}" for j in per_judgement if j != CLOSEST_METHOD)
    return name, v, f"{method}: {why}. {others[:1].upper() + others[1:]}"


def h2_from_claim(c) -> tuple[str, str]:
    """H2's verdict from the claims table's time-to-goal row (a two-tailed difference)."""
    if c.verdict == REPRODUCES:
        return "rejected, as in the paper: the times to goal differ (95 % interval of the difference excludes 0)", c.ours
    if c.verdict == NOT_SHOWN:
        return "not rejected (unlike the paper): the interval of the difference reaches 0", c.ours
    return "not testable", c.rule


def hypotheses(r: Results) -> list[tuple[str, str, str]]:
    """(name, verdict, reasoning) for H1 and H2. H1: the judgement closest to the paper's method,
    the others beside it. H2: the time to goal of both modes (claims table); the durations of all
    runs, which our end rules set, as a second line."""
    label = JUDGEMENT_LABELS[CLOSEST_METHOD]
    h1 = {j: h1_verdict(df[df["mode"] == "covert"]) for j, df in r.judged_condition.items()}
    out = [_headline("H1", h1, f"judged by the {label} with our criterion (a condition counts as reenacted when at "
                               f"least {H1_THRESHOLD:.0%} of its covert runs reach its goal; the paper states no number)")]
    cl = {c.key: c for c in r.claims}
    if not r.has_trials or "h2_times" not in cl:
        return out + [("H2", "not testable", "the log holds no trials")]
    v, why = h2_from_claim(cl["h2_times"])
    out.append(("H2", v, f"{cl['h2_times'].sample}: {why}"))
    return out


def _fallback_name(r: Results) -> str:
    st = (r.run or {}).get("settings") or {}
    return st.get("fallback") or "the logged"


def _storage_differs(r: Results) -> str:
    """What differs from the paper's storage room (issue 16 item 4), from the log."""
    s = r.storage
    if not s.get("available") or "percepts" not in s:
        return ""
    pc = s["percepts"].groupby("mode")
    if not {"overt", "covert"} <= set(pc.groups):
        return ""
    m = pc[["matching_start", "matching_in_room", "place_in_room_first", "place_last_in_room_s",
            "jumps_per_s_start"]].median()
    from analysis import distortions

    return (f"What differs: over the first {distortions.START_S:g} s a median {m.loc['covert', 'matching_start']:.0f} "
            f"hypotheses match covertly against {m.loc['overt', 'matching_start']:.0f} overtly (in the room: "
            f"{m.loc['covert', 'matching_in_room']:.0f} against {m.loc['overt', 'matching_in_room']:.0f}); the covert "
            f"imagined place lies in the room in a median {pct(m.loc['covert', 'place_in_room_first'])} of the first "
            f"{distortions.FIRST_STEPS} steps and is last there at {m.loc['covert', 'place_last_in_room_s']:.1f} s "
            f"(median), so the simulated percepts leave the storage room at once instead of oscillating in it as the "
            f"paper describes (Section 7.1)")


def tally(claims) -> dict[str, int]:
    """How many claims have each verdict (pass the counted ones: analysis.claims.tally)."""
    return {v: sum(c.verdict == v for c in claims) for v in VERDICTS}


def margin_changes(claims) -> list[str]:
    """The share claims (analysis.claims.Claim) whose verdict differs at another margin of SHARE_MARGINS."""
    out = []
    for c in claims:
        if c.kind != "share":
            continue
        at = {m: c.at_margin(m) for m in SHARE_MARGINS}
        if len(set(at.values())) > 1:
            out.append(f"{c.claim} ({c.role}): " + ", ".join(f"±{100 * m:.0f} {v}" for m, v in at.items()))
    return out


#: The sweep that judges the claims with the seed as the unit (README, docs/sweeps.md).
SEED_SWEEP = "docs/sweeps/paper-10-seeds.toml"


def one_seed_line(r: Results) -> str:
    seed = (r.run or {}).get("seed", "?")
    return (f"**These verdicts are one seed's (seed {seed}).** Seeds differ in their demonstrations and training, "
            f"which moves several verdicts; the claims judged with the seed as the unit (a verdict per seed, a "
            f"cluster-bootstrap interval over seeds and one verdict from them) come from `python -m psl_repro sweep "
            f"--grid {SEED_SWEEP} --out DIR` (its `sweep.md`, \"Claims over seeds\"), quoted in the README.")


def summary_lines(r: Results) -> list[str]:
    """What reproduced and what did not, by the claims table's rules, with a measured reason for each gap."""
    out = []
    cl = {c.key: c for c in r.claims}
    if r.claims:
        counted = [c for c in r.claims if c.counted]
        n = tally(counted)
        k = sum(n.values())
        ch = margin_changes(counted)
        at = {m: sum(c.at_margin(m) == REPRODUCES for c in counted) for m in SHARE_MARGINS}
        out.append(f"Counted claims of Sections 5, 7, 7.1 and 8 (table below; derived and alternative rows are shown, "
                   f"not counted): {n[REPRODUCES]} reproduce, {n[PARTLY]} partly, {n[NOT_SHOWN]} not shown, "
                   f"{n[DOES_NOT]} do not, {n[NOT_MEASURABLE]} not measurable, of {k}. Shares are judged within "
                   f"±{100 * SHARE_MARGIN:.0f} points of the paper's (ours); reproducing at ±5 / ±10 / ±15: "
                   + " / ".join(str(at[m]) for m in SHARE_MARGINS) + ("; " + "; ".join(ch) if ch else "") + ".")
    if "overt_split" in cl:
        c = cl["overt_split"]
        why = ""
        ctl = r.control.set_index("mode") if len(r.control) else pd.DataFrame()
        if c.verdict != REPRODUCES and "overt" in ctl.index:
            why = (f"; measured: the {_fallback_name(r)} fallback drove {pct(ctl.loc['overt', 'fallback_share'])} of the "
                   f"steps and {int(ctl.loc['overt', 'runs_with_collisions'])} runs touched an obstacle")
        out.append(f"Overt goal reaching **{c.verdict}**: {c.ours} against the paper's {c.paper}{why}.")
    judged = [(k, what) for k, what in (("covert_split_path", "by the paper's instrument, the dead-reckoned path"),
                                        ("covert_split", "beside it by the imagined place"),
                                        ("covert_coherent", "by a coherent reenactment (correct by the place, which "
                                                            f"never jumps over 2 m before the goal)")) if k in cl]
    if judged:
        out.append("Covert goal reaching (correct / other goal / failed): " + "; ".join(
            f"{what} **{cl[k].verdict}** ({'counted' if cl[k].counted else 'not counted'}): {cl[k].ours}"
            for k, what in judged) + ". Each judgement's sample and rule is its row of the claims table; the covert "
            "result is not called reproduced on the imagined place alone.")
    if "covert_split" in cl:
        cov = r.trials[r.trials["mode"] == "covert"]
        same = int((cov["place_goal"].fillna("") == cov["sensory_goal"].fillna("")).sum())
        ag = r.agreement.set_index("mode") if len(r.agreement) else pd.DataFrame()
        path_sens = (f"; the sensory classifier and the dead-reckoned path, which are independent, agree in "
                     f"{int(ag.loc['covert', 'agree'])} of {int(ag.loc['covert', 'n'])} (Classifier agreement)"
                     if "covert" in ag.index else "")
        out.append(f"The imagined place and the sensory classifier name the same goal in {same} of {len(cov)} covert "
                   "runs by construction (a place in a goal circle is a percept recorded there), so the classifier is "
                   f"no independent check of the place{path_sens}.")
    splits = covert_splits(r)
    if "path" in splits:
        pl = r.places.get("pooled") if r.places.get("available") else None
        if pl is not None and (pl["mode"] == "covert").any():
            q = pl[pl["mode"] == "covert"].iloc[0]
            runs = r.places["runs"]
            cr = runs[runs["mode"] == "covert"]
            at0 = int((cr["part_ways_s"] == 0).sum())
            out.append(f"Why the dead-reckoned path misses: it and the imagined place lie a median {q['gap_median']:.1f} m "
                       f"apart; in {at0} of {len(cr)} covert runs they are more than {distortions_part_m():g} m apart from "
                       "the first step on (the first matched percept was recorded elsewhere), so the imagined commands "
                       "do not carry the simulation where its percepts go.")
    if "storage_exit" in cl:
        c = cl["storage_exit"]
        shown = c.verdict == REPRODUCES
        line = (f"Storage-room prolongation (Section 7.1, Figure 10), exit much later covert: **{c.verdict}**: "
                f"exit {c.ours}, against the paper's {c.paper}")
        if not shown:
            differs = _storage_differs(r)
            line += f". {differs}" if differs else ""
        out.append(line + ".")
    if "lost_segment" in cl and "elevator_total" in cl:
        a, b = cl["lost_segment"], cl["elevator_total"]
        whole = all_of(a.verdict, b.verdict)
        out.append(f"Bed → elevator abbreviation (Figure 11) has two parts: covert runs shorter **{b.verdict}** "
                   f"(times to goal {b.ours}, against the paper's {b.paper}); a segment lost in covert runs only "
                   f"**{a.verdict}** ({a.ours}). The abbreviation as a whole: **{whole}**.")
    for name, v, why in hypotheses(r):
        out.append(f"{name} (Section 6): {v}; the paper's own conclusion (Section 8): {paper.CONCLUSIONS[name]}.")
    return out


def distortions_part_m() -> float:
    from analysis import distortions

    return distortions.PART_M


def differences(r: Results) -> list[str]:
    """One sentence per comparison with a published number."""
    out = []
    for mode in metrics.MODES:
        row = _mode_row(r.rates_mode, mode)
        if row is None:
            out.append(f"{mode}: the log holds no runs.")
            continue
        judged = {"path": row} if mode == "overt" else covert_splits(r)
        for j, g in judged.items():
            parts = []
            for o in metrics.OUTCOMES:
                ref = paper.GOAL_RATES[mode][o]
                inside = g[f"{o}_lo"] <= ref <= g[f"{o}_hi"]
                parts.append(f"{o.replace('_', ' ')} {pct(g[o])} against {pct(ref)} "
                             f"({'inside' if inside else 'outside'} our 95 % interval {pct(g[o + '_lo'])}–{pct(g[o + '_hi'])})")
            label = "true path" if mode == "overt" else JUDGEMENT_LABELS[j]
            out.append(f"{mode} goal-reach rates by the {label}: " + "; ".join(parts) + ".")
    splits = covert_splits(r)
    best, dist = closest_split({j: {o: s[o] for o in metrics.OUTCOMES} for j, s in splits.items()},
                               paper.GOAL_RATES["covert"])
    if best is not None:
        out.append(f"Closest to the paper's covert split in numbers: the {JUDGEMENT_LABELS[best]} "
                   f"({', '.join(f'{JUDGEMENT_LABELS[j]} {100 * d:.0f}' for j, d in dist.items())} percentage points "
                   f"off in total); closest in method: the {JUDGEMENT_LABELS[CLOSEST_METHOD]} (see Goal-reach rates).")
    ta = r.time_test_all
    if len(r.trials) and pd.notna(ta.get("student_p")):
        sig = ta["student_p"] < paper.TIME_TEST_P_BELOW and ta["welch_p"] < paper.TIME_TEST_P_BELOW
        out.append(f"Execution times, the paper's sample (durations of all runs): "
                   f"{'covert longer' if ta['mean_b'] > ta['mean_a'] else 'covert shorter'} ({ta['mean_a']:.1f} s overt, "
                   f"{ta['mean_b']:.1f} s covert); Student p = {p_text(ta['student_p'])}, Welch p = "
                   f"{p_text(ta['welch_p'])}: {'like' if sig else 'unlike'} the paper's p < {paper.TIME_TEST_P_BELOW}.")
    for j, tt in r.time_tests_judged.items():
        t, tc = tt[Outcome.REACHED], tt[Outcome.CORRECT]
        if pd.isna(t["student_p"]):
            out.append(f"Execution times (ours; covert by the {JUDGEMENT_LABELS[j]}): too few runs reached a goal for the t-test.")
            continue
        faster = "covert faster" if t["mean_b"] < t["mean_a"] else "overt faster"
        s = (f"Execution times (ours, not the paper's sample), covert by the {JUDGEMENT_LABELS[j]}: {faster} "
             f"({t['mean_a']:.1f} s overt, {t['mean_b']:.1f} s covert, the runs that reached a goal); Student p = "
             f"{p_text(t['student_p'])}, Welch p = {p_text(t['welch_p'])}. Over the correct-goal runs only: Student p = "
             f"{p_text(tc['student_p'])}, Welch p = {p_text(tc['welch_p'])}.")
        n_cov = int((r.trials["mode"] == "covert").sum())
        if t["n_b"] < 0.5 * n_cov:
            s += (f" Only {t['n_b']} of {n_cov} covert runs reached a goal by this judgement, so its covert sample is "
                  "small and selected.")
        out.append(s)
    st = r.storage
    if st.get("available"):
        tt = st["tests"].set_index("mode")
        for mode in metrics.MODES:
            if mode in tt.index:
                ref = paper.STORAGE_DELTA_P[mode]
                x = tt.loc[mode]
                way = "larger" if x["delta_in"] > x["delta_out"] else "smaller"
                claim = "larger in the room" if ref[0] == "<" else "no difference"
                out.append(f"Storage-room δ, {mode} ({st['condition']} runs, the paper's subset): {x['delta_in']:.3f} in the "
                           f"room against {x['delta_out']:.3f} elsewhere, {way} in the room; paired p = "
                           f"{p_text(x['paired_p'])} over runs, Welch p = {p_text(x['welch_p'])} over steps (paper: "
                           f"p {ref[0]} {ref[1]}, {claim}; a p counts as agreeing only with the paper's direction).")
    else:
        out.append(f"Storage-room test not available: {st.get('note')}.")
    c = r.control.set_index("mode") if len(r.control) else pd.DataFrame()
    if "covert" in c.index:
        out.append(f"{int(c.loc['covert', 'no_prediction_first_two'])} of {int(c.loc['covert', 'runs'])} covert runs "
                   "ended without a prediction in their first two steps (counted as failed by every judgement).")
    pl = r.places.get("pooled") if r.places.get("available") else None
    if pl is not None and (pl["mode"] == "overt").any():
        q = pl[pl["mode"] == "overt"].iloc[0]
        out.append(f"Percept aliasing, measured in overt runs: the imagined place lies a median {q['gap_median']:.2f} m "
                   f"from the true pose, but its 90th percentile is {q['gap_p90']:.1f} m.")
    return out


def novelty_rates(r: Results, plan) -> pd.DataFrame:
    """Correct rates on demonstrated against novel conditions, under every judgement."""
    demonstrated = {f"{b.start}-{b.goal}" for b in plan.behaviors}
    tr = r.trials.assign(kind=lambda d: d["condition"].map(lambda c: "demonstrated" if c in demonstrated else "novel"))
    rows = []
    for j, (oc, _) in metrics.JUDGEMENTS.items():
        g = metrics.goal_rates(tr, ("mode", "kind"), outcome=oc, seed=r.seed)
        for _, x in g.iterrows():
            rows.append({"mode": x["mode"], "conditions": x["kind"], "judgement": JUDGEMENT_LABELS[j], "runs": int(x["n"]),
                         Outcome.CORRECT: pct_ci(x[Outcome.CORRECT], x[f"{Outcome.CORRECT}_lo"],
                                                           x[f"{Outcome.CORRECT}_hi"])})
    df = pd.DataFrame(rows)
    if not len(df):
        return df
    return df.pivot_table(index=["mode", "conditions", "runs"], columns="judgement", values=Outcome.CORRECT, aggfunc="first",
                          sort=False).reset_index()
