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
REPRODUCES, PARTLY, DOES_NOT, NOT_MEASURABLE = "reproduces", "partly", "does not", "not measurable"
VERDICTS = (REPRODUCES, PARTLY, DOES_NOT, NOT_MEASURABLE)

#: Our threshold for H1 (the paper states none): a condition counts as reenacted when at least
#: this share of its covert runs reaches the correct goal.
H1_THRESHOLD = 0.5
#: The level below which a difference counts as significant when the paper gives no level.
ALPHA = 0.05
#: Issue 16's target for the storage prolongation: the covert exit at least this many times
#: the overt one (the paper: 17.5 s against 4.0 s, Section 7.1).
PROLONGATION_RATIO = 2.0
#: Fewest runs on a side for comparing two modes' times (ours): a median of fewer is no sample.
MIN_RUNS = 5


def _sign(x) -> int:
    return 0 if pd.isna(x) or x == 0 else (1 if x > 0 else -1)


def split_rule(ours: dict[str, tuple[float, float, float]], reference: dict[str, float]) -> tuple[str, str]:
    """A split of runs into outcomes (correct / other goal / failed, Section 7).

    ``ours`` maps each outcome to (share, low, high) of its 95 % interval. Reproduces when
    every share's interval covers the paper's; partly when some do (the others are named);
    does not when none does; not measurable without intervals.
    """
    inside, outside = [], []
    for o, ref in reference.items():
        v, lo, hi = ours.get(o, (np.nan, np.nan, np.nan))
        if pd.isna(lo) or pd.isna(hi):
            return NOT_MEASURABLE, f"no interval for {o.replace('_', ' ')}"
        (inside if lo <= ref <= hi else outside).append(o.replace("_", " "))
    if not outside:
        return REPRODUCES, "every share's 95 % interval covers the paper's"
    if inside:
        return PARTLY, (f"the interval of {', '.join(outside)} misses the paper's; "
                        + (f"that of {inside[0]} covers it" if len(inside) == 1 else
                           f"those of {', '.join(inside)} cover it"))
    return DOES_NOT, "no share's 95 % interval covers the paper's"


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


def difference_rule(effect: float, p: float, paper_sign: int, paper_p_below: float | None,
                    alpha: float = ALPHA) -> tuple[str, str]:
    """A test the paper reports as a significant difference (two-tailed).

    ``effect`` is ours (its sign is the direction, e.g. covert minus overt, or in room minus
    elsewhere), ``p`` our two-tailed p. ``paper_sign`` is the paper's direction (0: the paper
    states none). A test agrees only when its sign agrees. Reproduces: the sign agrees and p
    is below the paper's bound (``paper_p_below``, else ``alpha``); partly: the sign agrees
    and p < ``alpha`` but not below the paper's bound; does not: otherwise.
    """
    if pd.isna(effect) or pd.isna(p):
        return NOT_MEASURABLE, "too few runs for the test"
    bound = paper_p_below if paper_p_below is not None else alpha
    s = _sign(effect)
    if paper_sign and s != paper_sign:
        return DOES_NOT, f"the effect runs the other way (p = {p:.2g})"
    if p < bound:
        return REPRODUCES, f"p = {p:.2g} < {bound:g}" + (", same direction" if paper_sign else "")
    if p < alpha:
        return PARTLY, f"p = {p:.2g}: below {alpha:g} but not below the paper's {bound:g}"
    return DOES_NOT, f"p = {p:.2g} ≥ {alpha:g}: no significant difference"


def no_difference_rule(effect: float, p: float, alpha: float = ALPHA) -> tuple[str, str]:
    """A test the paper reports as not significant (p = 0.24, p = 0.14, Section 7.1): reproduces
    when ours is not significant at ``alpha`` either, does not when it is (its direction named)."""
    if pd.isna(effect) or pd.isna(p):
        return NOT_MEASURABLE, "too few runs for the test"
    if p >= alpha:
        return REPRODUCES, f"p = {p:.2g} ≥ {alpha:g}: no significant difference, as in the paper"
    return DOES_NOT, f"p = {p:.2g} < {alpha:g}: a significant difference ({'positive' if effect > 0 else 'negative'})"


def ordering_rule(diff: float, lo: float, hi: float, paper_sign: int, ratio: float | None = None,
                  min_ratio: float | None = None, n: tuple[int, int] | None = None) -> tuple[str, str]:
    """One mode's times longer (``paper_sign`` +1) or shorter (-1) than the other's.

    ``diff`` is ours (e.g. the covert median minus the overt median) with its 95 % interval
    (lo, hi); ``ratio`` covert over overt, checked against ``min_ratio`` when given.
    Reproduces: the interval lies wholly on the paper's side of 0 (and the ratio reaches
    ``min_ratio``); partly: the estimate is on the paper's side but the interval reaches 0 or
    the ratio falls short; does not: the estimate is 0 or on the other side; not measurable with
    fewer than MIN_RUNS runs on a side (``n``: the two sample sizes).
    """
    if pd.isna(diff):
        return NOT_MEASURABLE, "no runs on one side"
    if n is not None and min(n) < MIN_RUNS:
        return NOT_MEASURABLE, f"only {min(n)} runs on one side (fewer than {MIN_RUNS}, our minimum)"
    if _sign(diff) != paper_sign:
        return DOES_NOT, "the difference is zero or runs the other way"
    clear = pd.notna(lo) and pd.notna(hi) and (lo > 0 if paper_sign > 0 else hi < 0)
    big = min_ratio is None or (pd.notna(ratio) and (ratio >= min_ratio if paper_sign > 0 else ratio <= min_ratio))
    if clear and big:
        return REPRODUCES, "the interval excludes 0 on the paper's side" + (
            f" and the ratio {ratio:.2f} reaches {min_ratio:g}" if min_ratio is not None else "")
    why = [] if clear else ["the interval reaches 0"]
    if not big:
        why.append(f"the ratio {ratio:.2f} falls short of {min_ratio:g}")
    return PARTLY, "the paper's direction, but " + " and ".join(why)


def paired_shares_rule(ours: dict[str, tuple[float, float, float]], reference: dict[str, float],
                       lower: str) -> tuple[str, str]:
    """Two shares and their order (Section 8: any goal, covert 82 % below overt 94 %).

    Reproduces: both 95 % intervals cover the paper's values and ``lower`` is the lower of our
    two; partly: one of the two holds; does not: neither."""
    vals = {k: ours.get(k, (np.nan,) * 3) for k in reference}
    if any(pd.isna(v[1]) for v in vals.values()):
        return NOT_MEASURABLE, "no interval"
    cover = all(lo <= reference[k] <= hi for k, (_, lo, hi) in vals.items())
    other = next(k for k in reference if k != lower)
    order = vals[lower][0] < vals[other][0]
    if cover and order:
        return REPRODUCES, f"both intervals cover the paper's, and {lower} is lower"
    if cover or order:
        return PARTLY, (f"{lower} is lower, but an interval misses the paper's" if order else
                        f"both intervals cover the paper's, but {lower} is not lower")
    return DOES_NOT, f"an interval misses the paper's and {lower} is not lower"


def better_rule(a: tuple[int, int], b: tuple[int, int], alpha: float = ALPHA) -> tuple[str, str, float]:
    """Share a = k/n significantly larger than share b (Section 8: covert better at the correct
    goal). Fisher's exact test, two-sided (ours: the paper names no test). Reproduces: a is
    larger and p < ``alpha``; partly: larger, not significant; does not: not larger."""
    from scipy import stats

    (ka, na), (kb, nb) = a, b
    if na == 0 or nb == 0:
        return NOT_MEASURABLE, "no runs on one side", np.nan
    p = float(stats.fisher_exact([[ka, na - ka], [kb, nb - kb]]).pvalue)
    if ka / na <= kb / nb:
        return DOES_NOT, f"not larger (Fisher p = {p:.2g})", p
    if p < alpha:
        return REPRODUCES, f"larger, Fisher p = {p:.2g} < {alpha:g}", p
    return PARTLY, f"larger, but Fisher p = {p:.2g} ≥ {alpha:g}", p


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


def specific_rule(a: tuple[int, int], b: tuple[int, int], alpha: float = ALPHA) -> tuple[str, str, float]:
    """An effect seen in mode a only, not in mode b (Section 7.1: a lost segment in covert runs).
    Reproduces: a's share is larger, Fisher p < ``alpha``, and b's share is at most half of a's;
    partly: a's share is larger but not by both; does not: a's share is not larger."""
    verdict, why, p = better_rule(a, b, alpha)
    if verdict == NOT_MEASURABLE or verdict == DOES_NOT:
        return verdict, why, p
    (ka, na), (kb, nb) = a, b
    if verdict == REPRODUCES and kb / nb <= 0.5 * ka / na:
        return REPRODUCES, f"{ka}/{na} against {kb}/{nb}, Fisher p = {p:.2g}", p
    return PARTLY, f"{ka}/{na} against {kb}/{nb}, Fisher p = {p:.2g}: not specific", p


def all_of(*verdicts: str) -> str:
    """A claim made of parts: reproduces when every part does, does not when none does even partly."""
    v = [x for x in verdicts if x != NOT_MEASURABLE]
    if not v:
        return NOT_MEASURABLE
    if all(x == REPRODUCES for x in v) and len(v) == len(verdicts):
        return REPRODUCES
    if all(x == DOES_NOT for x in v):
        return DOES_NOT
    return PARTLY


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
    done = g[g["correct"] >= threshold]
    k, n = len(done), len(g)
    weakest = g.sort_values(["correct", "condition"]).iloc[0]
    detail = (f"{k} of {n} conditions reach the correct goal in at least {threshold:.0%} of their covert runs (our "
              f"threshold); the weakest is {weakest['condition']} with {pct(weakest['correct'])} of {int(weakest['n'])} runs")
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
    if ps >= 0.05 and pw >= 0.05:
        return "not rejected (unlike the paper): no difference at the 5 % level", means
    return f"undecided: p between {level} and 0.05 by at least one test", means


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


def hypotheses(r: Results) -> list[tuple[str, str, str]]:
    """(name, verdict, reasoning) for H1 and H2. H1: the judgement closest to the paper's method,
    the others beside it. H2: the paper's sample (the durations of all runs, Section 7.1), the
    tests over the runs that reached a goal beside it, labelled as ours."""
    label = JUDGEMENT_LABELS[CLOSEST_METHOD]
    h1 = {j: h1_verdict(df[df["mode"] == "covert"]) for j, df in r.judged_condition.items()}
    out = [_headline("H1", h1, f"judged by the {label} with our criterion (a condition counts as reenacted when at "
                               f"least {H1_THRESHOLD:.0%} of its covert runs reach its goal; the paper states no number)")]
    if not r.has_trials:
        return out + [("H2", "not testable", "the log holds no trials")]
    v, why = h2_verdict(r.time_test_all)
    ours = "; ".join(f"covert by the {JUDGEMENT_LABELS[j]}: {h2_verdict(t['reached'])[1]}"
                     for j, t in r.time_tests_judged.items())
    out.append(("H2", v, f"the paper's test (two-tailed, over the durations of all runs): {why}. Ours, over the runs "
                         f"that reached a goal only: {ours}"))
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
    """How many claims have each verdict."""
    return {v: sum(c.verdict == v for c in claims) for v in VERDICTS}


def summary_lines(r: Results) -> list[str]:
    """What reproduced and what did not, by the claims table's rules, with a measured reason for each gap."""
    out = []
    cl = {c.key: c for c in r.claims}
    if r.claims:
        n = tally(r.claims)
        out.append(f"Claims of Sections 7, 7.1 and 8 (table below): {n[REPRODUCES]} reproduce, {n[PARTLY]} partly, "
                   f"{n[DOES_NOT]} do not, {n[NOT_MEASURABLE]} not measurable, of {len(r.claims)}.")
    if "overt_split" in cl:
        c = cl["overt_split"]
        why = ""
        ctl = r.control.set_index("mode") if len(r.control) else pd.DataFrame()
        if c.verdict != REPRODUCES and "overt" in ctl.index:
            why = (f"; measured: the {_fallback_name(r)} fallback drove {pct(ctl.loc['overt', 'fallback_share'])} of the "
                   f"steps and {int(ctl.loc['overt', 'runs_with_collisions'])} runs touched an obstacle")
        out.append(f"Overt goal reaching {c.verdict} ({c.rule}): {c.ours} against the paper's {c.paper}{why}.")
    if "covert_split" in cl:
        c = cl["covert_split"]
        cov = r.trials[r.trials["mode"] == "covert"]
        same = int((cov["place_goal"].fillna("") == cov["sensory_goal"].fillna("")).sum())
        out.append(f"Covert goal reaching by the imagined place (closest to the paper's by-eye method) {c.verdict} "
                   f"({c.rule}): {c.ours} against the paper's {c.paper}. The sensory classifier names the same goal "
                   f"in {same} of {len(cov)} covert runs, by construction (a place in a goal circle is a percept "
                   "recorded there), so it is no independent check.")
    splits = covert_splits(r)
    if "path" in splits:
        s = splits["path"]
        pl = r.places.get("pooled") if r.places.get("available") else None
        why = ""
        if pl is not None and (pl["mode"] == "covert").any():
            q = pl[pl["mode"] == "covert"].iloc[0]
            why = (f"; measured: the dead-reckoned path and the imagined place lie a median {q['gap_median']:.1f} m "
                   f"apart, and part ways (> {1.0:g} m for 1 s) after a median {q['part_ways_s_median']:.1f} s, so the "
                   "imagined commands do not carry the simulation where its percepts go")
        out.append(f"Covert judged by the dead-reckoned path alone: {pct(s['correct'])} correct{why}.")
    if "storage_exit" in cl:
        c = cl["storage_exit"]
        shown = c.verdict == REPRODUCES
        line = (f"Storage-room prolongation (Section 7.1, Figure 10) {'shows' if shown else 'does not show'}: "
                f"exit {c.ours}, against the paper's {c.paper}")
        if not shown:
            differs = _storage_differs(r)
            line += f". {differs}" if differs else ""
        out.append(line + ".")
    if "lost_segment" in cl and "elevator_total" in cl:
        a, b = cl["lost_segment"], cl["elevator_total"]
        shown = a.verdict == REPRODUCES and b.verdict == REPRODUCES
        out.append(f"Bed → elevator abbreviation (Figure 11) {'shows' if shown else 'does not show'} as the paper's "
                   f"(a covert-specific lost segment and shorter covert runs): {a.ours} ({a.verdict}); times to the "
                   f"correct goal {b.ours} ({b.verdict}: {b.rule}), against the paper's {b.paper}.")
    for name, v, why in hypotheses(r):
        out.append(f"{name} (Section 6): {v}; the paper's own conclusion (Section 8): {paper.CONCLUSIONS[name]}.")
    return out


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
        t, tc = tt["reached"], tt["correct"]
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
                         "correct": pct_ci(x["correct"], x["correct_lo"], x["correct_hi"])})
    df = pd.DataFrame(rows)
    if not len(df):
        return df
    return df.pivot_table(index=["mode", "conditions", "runs"], columns="judgement", values="correct", aggfunc="first",
                          sort=False).reset_index()
