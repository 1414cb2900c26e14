"""The report's sections: each a function ``section(doc, inputs)`` of one typed
:class:`~psl_repro.report.inputs.ReportInputs`, run in ``SECTIONS`` order (or
``GOALLESS_SECTIONS`` for a log without goals) by :func:`psl_repro.report.build`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from psl_repro.outcomes import STEP_SECONDS, Outcome
from psl_repro.report.figures import CAPTIONS, DIAGNOSTICS, FIGURES
from psl_repro.report.inputs import ReportInputs
from psl_repro.report.render import Doc

# ------------------------------------------------------------------ the report
# Each section is a function (doc, inputs: ReportInputs) -> None; build() runs them in
# SECTIONS order, so a new section is one function and one entry.
def section_title(d: Doc, x: ReportInputs) -> None:
    from analysis import paper, results as R, verdicts

    r, plan = x.results, x.plan
    run = r.run
    d.h(1, f"psl_repro report: {run.get('run_id') or 'run'}")
    if r.claims:
        d.p(verdicts.one_seed_line(r))
    d.p("**Summary.**")
    d.ul(verdicts.summary_lines(r))
    d.p(f"Reproduction of {paper.CITATION}. Every number below is computed from the run's log "
        f"(`log.duckdb`); the paper's published numbers come from `analysis/paper.py`. Bootstrap intervals: "
        f"95 %, percentile method, {R.metrics.N_RESAMPLES} resamples, seed {r.seed}.")
    facts = [f"learner **{run.get('learner', 'psl')}**" + (" (the nearest-neighbour baseline, docs/baselines.md)"
                                                         if run.get("learner") == "knn" else "")]
    facts += as_run_facts(run.get("settings") or {}, (r.model or {}).get("params") or {})
    facts += [f"profile **{run.get('profile', '?')}**, seed {run.get('seed', '?')}, {len(r.trials)} trials "
             f"({', '.join(f'{m}: {n}' for m, n in r.trials.groupby('mode').size().items())}) on map '{plan.name}'"]
    if r.model:
        m = r.model
        roots = "" if m.get("n_roots") is None else f"{m['n_roots']} roots, "
        facts.append(f"model {m['model_id']}: **{m['n_hypotheses']} hypotheses** ({roots}mean length "
                     f"{m['mean_length']:.2f}, longest {m['max_length']}), {m['epochs']} epochs, trained in "
                     f"{m['train_seconds']:.1f} s")
    d.ul(facts)


#: Where the paper's text and the authors' code disagree (docs/psl.md, "Paper versus reference"):
#: setting -> (row, value the code ran, what it means, what the text has instead).
AS_RUN = {
    "overt_history": (4, "sensors", "laser only, as the authors' code ran it", "the text's event also holds the command"),
    "train_skip": (5, 20, "the first 20 targets of each demonstration skipped, as the authors' trainer",
                   "the text teaches every event"),
    "train_order": (6, "rounds", "one demonstration of every behaviour per round, as the authors' trainer",
                    "the text shuffles all 12"),
    "fallback": (7, "reference", "the authors' obstacle avoidance plus straight on", "the text describes none"),
    "parent_choice": (14, "last", "training extends the last qualifying hypothesis in the authors' match order",
                      "the text gives no rule"),
}
#: What a log written before a setting existed used.
AS_RUN_LEGACY = {"overt_history": "events", "train_skip": 0, "train_order": "shuffled", "fallback": "straight",
                 "parent_choice": "best"}


def as_run_facts(settings: dict, params: dict) -> list[str]:
    """One line per text-versus-code choice of the run (rows 4-7 and 14 of docs/psl.md's table)."""
    values = {**AS_RUN_LEGACY, **{k: v for k, v in {**params, **settings}.items() if k in AS_RUN}}
    lines = []
    for key, (row, code, means, text) in AS_RUN.items():
        v = values[key]
        side = "the authors' code" if v == code else "not the authors' code"
        lines.append(f"{key} **{v}** ({side}; docs/psl.md, Paper versus reference, row {row}: "
                     + (f"{means}; {text})" if v == code else f"the code ran {code!r}: {means})"))
    return lines


def section_claims(d: Doc, x: ReportInputs) -> None:
    from analysis import results as R, verdicts as V

    r = x.results
    d.h(2, "Claims of Sections 7, 7.1 and 8")
    if not r.claims:
        d.p("**Not available:** the log holds no trials.")
        return
    d.p("One row per quantitative claim of the paper's Sections 5, 7, 7.1 and 8; the paper's values come from "
        "`analysis/paper.py`, ours from this log. Each verdict follows the rule of its kind in `analysis/verdicts.py`, "
        f"named in the last columns: **{V.REPRODUCES}**, **{V.PARTLY}** (a claim of parts, some of which hold), "
        f"**{V.NOT_SHOWN}** (the data decide neither way), **{V.DOES_NOT}** or **{V.NOT_MEASURABLE}**. "
        + " ".join(f"**{k.capitalize()}**: {t}." for k, t in V.RULE_TEXT.items() if k != "pattern")
        + " A claim of the paper's text (every condition, every behaviour, the two largest differences) is judged "
        "by its own rule, named in its row. Times are the time to goal (the correct goal first reached, overt by the "
        "true path, covert by the imagined place) in the correct runs, for both modes; durations, which our end rules "
        "set, are a second, labelled line. **Counted** rows are independent facts; **derived** rows recombine the "
        "same tables (H1 and Section 8 read the splits' trials) and **alternative** rows judge a counted claim "
        "another way (another covert judgement, the goal context's δ): both are shown and never counted. The "
        f"share margin ±{100 * V.SHARE_MARGIN:.0f} points is ours (the paper's 180 runs alone give about ±7 for "
        f"65 %); the verdicts at ±{100 * V.SHARE_MARGINS[0]:.0f} and ±{100 * V.SHARE_MARGINS[-1]:.0f} are in the summary. "
        "Intervals: 95 % bootstrap (the paper's side a binomial draw of its 180 runs); their generators come from "
        "`psl_repro/seeding.py`.")
    d.table(R.claims_table(r))


def section_hypotheses(d: Doc, x: ReportInputs) -> None:
    from analysis import paper, verdicts

    r = x.results
    d.h(2, "The paper's hypotheses (Section 6)")
    items = []
    for name, verdict, why in verdicts.hypotheses(r):
        items.append(f"**{name}** — {paper.HYPOTHESES[name]} Paper (Section 7): {paper.FINDINGS[name]}. "
                     f"**This run: {verdict}.** {why[:1].upper() + why[1:]}.")
    d.ul(items)


def section_goal_rates(d: Doc, x: ReportInputs) -> None:
    from analysis import results as R, verdicts

    r, plan = x.results, x.plan
    d.h(2, "Goal-reach rates")
    d.p("Three judgements of a covert run, each seeing the whole simulation (a covert trial ends when the "
        "simulation comes to rest, when nothing matches, or at the step limit): the **dead-reckoned path** (the "
        "predicted commands integrated from the start pose) entering a goal circle; the **imagined place** (for "
        "each step, the demonstration pose where the drawn hypothesis's percept was recorded) entering a goal "
        "circle; and the **sensory classifier** (the percepts dwelling on those a demonstration recorded in a "
        "goal circle). Overt runs are judged by their true path; their other two columns validate the "
        "judgements where the pose is known.")
    d.table(R.rates_table(r))
    d.h(3, "Covert runs: the three judgements against the paper")
    d.table(R.covert_rates_table(r))
    d.p(f"Closest to the paper's method: the **{R.JUDGEMENT_LABELS[verdicts.CLOSEST_METHOD]}**, because "
        f"{verdicts.CLOSEST_METHOD_WHY}.")
    cov = r.trials[r.trials["mode"] == "covert"]
    if len(cov):
        same = int((cov["place_goal"].fillna("") == cov["sensory_goal"].fillna("")).sum())
        d.p(f"The imagined place and the sensory classifier name the same goal (or none) in {same} of {len(cov)} covert "
            "runs. They nearly agree by construction: a place inside a goal circle means the percept is one that a "
            "demonstration recorded there, which is what the classifier looks for (it also asks for 5 steps in a row).")
    d.h(3, "Per condition (overt: true path; covert: imagined place)")
    d.table(R.condition_table(r, judgement=verdicts.CLOSEST_METHOD))
    d.h(3, "Demonstrated against novel conditions (correct goal)")
    d.table(x.novelty if x.novelty is not None else verdicts.novelty_rates(r, plan))


def section_times(d: Doc, x: ReportInputs) -> None:
    from analysis import paper, results as R

    r = x.results
    d.h(2, "Execution times: overt against covert")
    d.p(f"Two-tailed two-sample t-tests, overt against covert. The first row is the paper's sample (Section 7.1: "
        f"\"over all runs\", p < {paper.TIME_TEST_P_BELOW}): the duration of every run, which needs no judgement of "
        "the goal. The other rows are ours: the time at which a goal was first reached, covert by each judgement, over "
        "the runs that reached a goal and over the correct-goal runs only. **Student's** test assumes equal variances "
        "(pooled); **Welch's** does not. The direction column gives the sign of each effect. Per condition: Figure 9.")
    d.table(R.time_table(r))


def section_agreement(d: Doc, x: ReportInputs) -> None:
    from analysis import results as R

    r = x.results
    d.h(2, "Classifier agreement")
    d.p("How often the path-based goal equals the sensory classifier's goal (runs where neither finds a goal agree).")
    d.table(R.agreement_table(r))
    for mode in ("overt", "covert"):
        d.p(f"{mode}: path-based outcome (rows) against sensory outcome (columns)")
        d.table(r.crosstabs[mode], index=True)


def section_places(d: Doc, x: ReportInputs) -> None:
    from analysis import distortions, results as R

    r = x.results
    d.h(2, "Distortions seen in the imagined-place track (Section 7.1)")
    pl = r.places
    if not pl.get("available"):
        d.p(f"**Not available:** {pl.get('note')}.")
        return
    d.p(f"Per run, the imagined place is followed along the goal behaviour's route (remaining route length, from "
        f"the demonstration step of each place). A **jump** is a place move of more than {distortions.JUMP_M:g} m in "
        f"one step (the robot moves at most 0.03 m); a **back-jump** lengthens the remaining route (the oscillating "
        f"percepts the paper blames for Figure 10's prolonged simulation), a **forward jump** shortens it (the "
        f"shape Figure 11's lost segment would take, though jumps are counted in overt runs too). The paper argues that many matching hypotheses drive the oscillation: the table "
        f"compares n_matching at back-jumps with the other steps, and the rank correlation (Spearman) over runs of "
        f"back-jumps per second with mean n_matching. The **gap** is the distance between the pose (true overt, "
        f"dead-reckoned covert) and the imagined place; the tracks **part ways** when it stays above "
        f"{distortions.PART_M:g} m for {distortions.PART_DWELL} steps.")
    d.table(R.places_table(r))


def section_storage(d: Doc, x: ReportInputs) -> None:
    from analysis import results as R

    r = x.results
    d.h(2, "Storage-room distortion (Section 7.1, Figure 10)")
    s = r.storage
    if s.get("available"):
        d.p(f"Runs of {s['condition']} (the paper's subset); room polygon from {s['rooms_source']}. Prediction error δ "
            "of the most confident context (largest γ) at each step, in the room against the rest of the path. Two "
            "two-tailed tests: paired t-test over runs of each run's mean δ (runs with steps on both sides), and "
            "Welch's t-test over all steps (steps are autocorrelated, so its p is optimistic). Exit: first step "
            "outside the room (overt by the true pose, covert by the dead-reckoned one, as the paper's Figure 5B); "
            "exit times are summarised by their median with a bootstrap interval, here and in Figure 10.")
        d.table(R.storage_table(r))
        d.p("The paper's own δ comparison (Section 7.1): δ of overt against covert runs over their room periods, "
            "each run's mean over the paper's window (p = 0.24 in the paper, no difference); the test is in the claims "
            "table.")
        d.table(x.windows if x.windows is not None else R.window_table(r))
        d.p("What the percepts do at the start (medians over runs): the number of matching hypotheses over the first "
            "seconds and while the pose is in the room (the paper: \"a relatively large number\" until the exit, "
            "Figure 10C, D), how much of the first steps the imagined place spends in the room, when it is last there, "
            "and how often it jumps (the paper's \"oscillating perceptions\", Section 7.1).")
        d.table(R.percepts_table(r))
        d.p("Matching hypotheses over time, mean per second over the runs (Figure 10C, D; the paper: a long initial "
            "period of many matches covertly, a short one overtly):")
        d.table(R.matching_table(r))
        d.p("With δ of the goal context instead (it never saw the storage room, so its δ there is near 1):")
        d.table(R.storage_table(r, "tests_goal_context"))
        d.p("Our addition, over every run starting in the storage room (all three goals; not the paper's subset, so "
            "no paper p beside it):")
        d.table(R.storage_table(r, "tests_all_starts"))
    else:
        d.p(f"**Not available:** {s.get('note')}.")


def section_abbreviation(d: Doc, x: ReportInputs) -> None:
    from analysis import distortions, results as R

    r = x.results
    d.h(2, "Bed → elevator abbreviation (Figure 11)")
    a = r.abbreviation
    if a.get("available"):
        d.p(f"Similarity measure: PSL's event membership over the 20 sectors with width ε = {distortions.WIDTH} m. "
            f"Elevator-approach resemblance: best membership to the percepts the {a['behavior']} demonstrations recorded "
            f"on their last {distortions.APPROACH_M:g} m before the goal (onset: ≥ {distortions.THRESHOLD} for "
            f"{distortions.DWELL} steps). Percept localisation: each percept is placed where the demonstrations recorded "
            f"the percept it resembles most; a skip is a jump of more than {distortions.SKIP_M:g} m forward along the "
            f"{a['behavior']} route that lasts {distortions.DWELL} steps. The skipped segment begins where the percepts "
            "were localised just before the jump.")
        d.ul(R.abbreviation_lines(r))
    else:
        d.p(f"**Not available:** {a.get('note')}.")


def section_model_and_run(d: Doc, x: ReportInputs) -> None:
    from analysis import results as R

    r = x.results
    d.h(2, "Model and run")
    run = r.run
    if r.model:
        m = r.model
        d.p("Hypotheses per context (a hypothesis can belong to several contexts): " +
            ", ".join(f"{k}: {v}" for k, v in m["hypotheses_per_context"].items()) + ".")
        d.p("Hypothesis lengths: " + ", ".join(f"{k}: {v}" for k, v in m["length_histogram"].items()) + ".")
        curve = m["training_curve"].rename(columns={"correct_fraction": "correct fraction", "n_hypotheses": "hypotheses"})
        d.table(curve)
    d.p("Run time: " + "; ".join(run_time_parts(run, x.timing)) + ".")
    d.table(r.control.assign(fallback_share=r.control["fallback_share"].map(R.pct)) if len(r.control) else r.control)


def run_time_parts(run: dict, timing: dict) -> list[str]:
    """The run-time line: logged phases (wall clock), the trials' summed worker time, and the
    report's own steps; each label once."""
    labels = {"run": "whole run", "trials": "trials (wall clock)"}
    parts = [f"{labels.get(k[: -len('_seconds')], k[: -len('_seconds')])}: {v:.1f} s" for k, v in run.items()
             if k.endswith("_seconds") and k != "trial_wall_seconds" and pd.notna(v)]
    parts.append(f"{run.get('n_trials', 0)} trials, {run.get('trial_steps', 0) or 0} steps, "
                 f"{(run.get('trial_wall_seconds') or 0):.1f} s of worker time")
    parts += [f"{k}: {v:.1f} s" for k, v in timing.items() if v is not None]
    return parts


def section_differences(d: Doc, x: ReportInputs) -> None:
    from analysis import verdicts

    r = x.results
    d.h(2, "Differences from the paper")
    d.ul(verdicts.differences(r))


def section_control(d: Doc, x: ReportInputs) -> None:
    from analysis.results import pct
    from psl_repro.verification import required

    r, figures = x.results, x.figures
    d.h(2, "Overt control")
    v = r.verifications
    if len(v):
        bad = v[~v["passed"]]
        runs = int(v["runs"].iloc[0])
        d.p("**The paper's demonstration check** (Section 5): PSL trained on one behaviour's demonstrations alone "
            f"drives that behaviour's own condition ({int(v['runs'].iloc[0])} overt runs each, {int(v['epochs'].iloc[0])} "
            f"epochs). A behaviour passes with at least {required(runs)} of {runs} correct. "
            + ("All behaviours pass." if not len(bad) else
               f"**Warning: {', '.join(f'{b} {c}/{n}' for b, c, n in bad[['behavior', Outcome.CORRECT, 'runs']].itertuples(index=False))} "
               f"below {required(runs)} of {runs}** (the paper: all passed); docs/world.md gives the measured causes."))
        t = v.assign(correct=v[Outcome.CORRECT].astype(str) + " / " + v["runs"].astype(str),
                     fallback_share=v["fallback_share"].map(pct),
                     collisions=v["collisions"].astype(str) + " / " + v["runs"].astype(str),
                     passed=v["passed"].map({True: "pass", False: "FAIL"}))
        d.table(t[["behavior", Outcome.CORRECT, "fallback_share", "collisions", "passed"]].rename(
            columns={"fallback_share": "fallback steps", "collisions": "runs touching a wall"}))
    else:
        d.p("The demonstration check (Section 5) was not run for this log (quick profile or --no-verify).")
    c = r.control_conditions
    if len(c):
        d.p("**Per condition** (overt): the share of steps the fallback drove (no hypothesis matched), runs that "
            "touched a wall or furniture, runs that lost their match at least once, and where they first lost it "
            "(median place, commonest room), and how far the imagined place lagged behind the robot there (median, m).")
        t = c.assign(correct=c[Outcome.CORRECT].map(pct), fallback_share=c["fallback_share"].map(pct),
                     first_loss=[("–" if np.isnan(lx) else f"({lx:.1f}, {ly:.1f})") for lx, ly in
                                 zip(c["first_loss_x"], c["first_loss_y"])])
        cols = ["condition", "runs", Outcome.CORRECT, "fallback_share", "runs_with_collisions", "runs_losing_match", "first_loss"]
        if "place_lag_m" in t:
            t["place_lag_m"] = t["place_lag_m"].map(lambda v: "–" if np.isnan(v) else f"{v:.2f}")
            cols.append("place_lag_m")
        if "first_loss_room" in t:
            t["first_loss_room"] = t["first_loss_room"].fillna("–")
            cols.append("first_loss_room")
        d.table(t[cols])
    lo = r.losses
    if len(lo):
        d.p(f"**First losses** ({len(lo)} overt runs): the nearest demonstrated event misses on a median "
            f"{lo['n_missed'].median():.0f} dimension(s), by a median {100 * lo['worst_excess'].median():.0f} % beyond "
            f"the membership width; a motor dimension is among them in {100 * lo['motor_missed'].mean():.0f} % of "
            "the losses. A miss on the laser sectors alone means the robot saw the place from a pose no "
            "demonstration took (docs/world.md).")
        if "place_lag_m" in lo and lo["place_lag_m"].notna().any():
            lag, hd = lo["place_lag_m"].dropna(), lo["heading_lag_deg"].dropna()
            d.p(f"**Where PSL thought the robot was** just before the loss: the imagined place of the last step "
                f"PSL drove lies a median {lag.median():.2f} m from the robot (90th percentile {lag.quantile(0.9):.2f} m), "
                f"and that demonstration step's heading differs from the robot's by a median "
                f"{hd.abs().median():.0f}° ({len(lag)} losses). A lag at a turn means the robot kept replaying the "
                "part of the route before it and turned late (docs/world.md).")
    path, err = figures.get("diag_lost_matches", (None, "not drawn"))
    d.img(path, CAPTIONS["diag_lost_matches"], err)


def section_takeover(d: Doc, x: ReportInputs) -> None:
    """Why overt runs of the demonstrated conditions miss their goal (analysis/takeover.py)."""
    from analysis import takeover as T
    from analysis.text import pct

    r, figures = x.results, x.figures
    step = x.step_seconds or STEP_SECONDS
    diag = getattr(r, "takeover", None) or {}
    d.h(2, "The take-over of demonstrated routes")
    if not diag.get("available"):
        d.p(f"Not diagnosed: {diag.get('why') or 'no diagnosis in the results'}.")
        return
    d.p(f"Each lost overt run of a demonstrated condition (start → goal of a behaviour, every context trained, "
        f"λ as logged) is read step by step. Its course *turns away* from the route at the first step from which "
        f"it stays over {T.OFF_ROUTE_M} m from every demonstrated pose of the behaviour for "
        f"{T.OFF_ROUTE_STEPS * step:.0f} s. A hypothesis's *origin* is the behaviour whose demonstration recorded its "
        f"target: a target of another origin drives the robot as that demonstration drove. In the "
        f"{T.WINDOW_STEPS * step:.0f} s before the turn-away the log gives the drawn origins; the matching set and "
        "the powers of each draw are recomputed from the model and the logged events through the engine's own rules "
        "(the runner's history, `PSL.powers`: eq. 8 under the logged λ), and checked against the logged number of "
        "matches at every step. A run is *taken over* when at least half of those draws were of another origin; its "
        "take-over *began* at the start of the last stretch of mostly other-origin draws (over 1 s).")
    if not diag.get("model"):
        d.p("The model file of this log is missing, so the powers were not recomputed.")
    t = T.behaviour_table(diag)
    if len(t):
        show = t.copy()
        for c in ("drawn other origins (2 s before)", "other origins' power share", "other drawn, no route candidate",
                  "others' power via the route's record"):
            show[c] = show[c].map(pct)
        for c in ("take-over began (m along)", "turned away (m along)"):
            show[c] = show[c].map(lambda v: "–" if pd.isna(v) else f"{v:.1f}")
        d.table(show)
        mism = int(diag["runs"].get("recompute_mismatches", pd.Series(dtype=float)).fillna(0).sum())
        d.p(f"Recomputation: {mism} step(s) where the recomputed matching set differs from the log's "
            "(number of matches or the drawn hypothesis).")
    else:
        d.p("No overt run of a demonstrated condition was lost.")
    for b, route in diag.get("routes", {}).items():
        st = T.shared_stretch(route)
        if st is not None and len(t) and b in set(t["behaviour"]):
            d.p(f"**{b}, driven exactly along its first demonstration**: the other origins hold at least 20 % of the "
                f"draw's power from {st[0]:.1f} to {st[1]:.1f} m along the route (at most {pct(st[2])}); there the "
                "route's views are shared with the other behaviours' routes.")
    said = T.statement(diag)
    if said:
        d.p(said)
    notes = diag.get("check_notes", {})
    ch = diag.get("check")
    if notes:
        d.p("**The demonstration check's failed runs** (PSL trained on the behaviour alone, no other origin exists; "
            "as the check logged them, or for an older log rerun from its seed): "
            + "; ".join(f"{b}: {n}" for b, n in notes.items()) + ".")
    c = T.control_table(diag)
    if len(c):
        d.p("**Lost on the route, not taken over**: the lost overt runs of another verdict beside the check's "
            "failed runs. Where both turn away and end at the same places, the control fails there on the "
            "behaviour's own hypotheses (docs/world.md), whatever the other contexts do.")
        d.table(c.assign(**{"turned away (m along)": c["turned away (m along)"].map(lambda v: f"{v:.1f}"),
                            "fallback (2 s before)": c["fallback (2 s before)"].map(pct)}))
    path, err = figures.get("diag_takeover", (None, "not drawn"))
    d.img(path, CAPTIONS["diag_takeover"], err)


def captions(r) -> dict[str, str]:
    """The captions, with how typical each example is, computed from the log (issue 17, items 6 and 8)."""
    from paper_figures import common
    from paper_figures.fig05_laser_scans import CONDITION

    out = dict(CAPTIONS)
    if r.has_trials:
        parts = []
        for mode in ("overt", "covert"):
            row, how, k, n = common.typical(r.trials, CONDITION, mode)
            if row is not None:
                parts.append(f"{mode} trial {row['trial_id']}: {how}")
        g = r.trials[(r.trials["condition"] == CONDITION) & (r.trials["mode"] == "covert")]
        if len(g):
            parts.append(f"the dead-reckoned path reaches the kitchen in {int((g['outcome'] == Outcome.CORRECT).sum())} of "
                         f"{len(g)} covert runs")
        out["fig05_laser_scans"] += " Here: " + "; ".join(parts) + "."
    a = r.abbreviation
    if a.get("available"):
        runs = a["runs"]
        k = {m: (int(runs.loc[runs["mode"] == m, "skip_s"].notna().sum()), int((runs["mode"] == m).sum()))
             for m in ("overt", "covert")}
        out["fig11_bed_elevator"] += (f" The same detector finds a jump in {k['covert'][0]} of {k['covert'][1]} covert "
                                      f"and {k['overt'][0]} of {k['overt'][1]} overt runs, so a jump alone is not the "
                                      "paper's lost segment (claims table).")
    return out


def explore_links(r) -> dict[str, list[str]]:
    """Explorer URLs (docs/explore.md) of the trials a figure shows, chosen by the figure's own rule:
    Figure 5's overt and covert examples side by side, Figure 11's covert example beside its
    overt partner. Start the viewer with ``python -m psl_repro explore --db log.duckdb``."""
    from paper_figures import fig05_laser_scans as f5, fig11_bed_elevator as f11
    from psl_repro.explore.links import view_url

    out: dict[str, list[str]] = {}
    t = r.trials
    if t is None or not len(t):
        return out
    overt, _ = f5.choose(t, "overt")
    covert, _ = f5.choose(t, "covert")
    if overt is not None and covert is not None:
        out["fig05_laser_scans"] = [f"overt trial {int(overt['trial_id'])} beside covert trial {int(covert['trial_id'])}: "
                                    f"{view_url(int(overt['trial_id']), compare=int(covert['trial_id']))}"]
    ab = r.abbreviation or {}
    runs = ab.get("runs") if isinstance(ab, dict) and ab.get("available") else None
    ex = f11.example(runs) if runs is not None and len(runs) else None
    if ex is not None:
        tid = int(ex["trial_id"])
        row = t[t["trial_id"] == tid]
        partner = overt_partner(t, row.iloc[0]) if len(row) else None
        other = None if partner is None else int(partner["trial_id"])
        said = lambda r: f" ({r['outcome']})" if "outcome" in r else ""  # noqa: E731
        out["fig11_bed_elevator"] = [f"covert trial {tid}{said(row.iloc[0]) if len(row) else ''}"
                                     + (f" beside overt trial {other}{said(partner)}" if other is not None else "")
                                     + f": {view_url(tid, compare=other)}"]
    return out


def overt_partner(trials, covert):
    """The overt run to compare a covert run with: one of its condition that reached the goal
    (the route the covert run should have imagined), its own repetition's when that one did,
    else the nearest repetition's; any overt run of the condition when none reached it."""
    same = trials[(trials["mode"] == "overt") & (trials["condition"] == covert["condition"])]
    if not len(same):
        return None
    good = same[same["outcome"] == Outcome.CORRECT] if "outcome" in same else same
    pool = good if len(good) else same
    order = (pool["repetition"] - int(covert["repetition"])).abs()
    return pool.assign(_d=order).sort_values(["_d", "trial_id"]).iloc[0]


def section_lambda(d: Doc, x: ReportInputs) -> None:
    """λ modes without a goal (docs/recognition.md): where the robot goes from each start."""
    from analysis import recognition as AR

    r, plan = x.results, x.plan
    t = r.trials
    modes = AR.lambda_modes(t)
    d.h(2, f"λ mode {', '.join(modes)}: where the robot goes from each start")
    d.p("No context is the goal: under **all** every context has λ = 1.0 throughout (the reference's "
        "`setAllActive`); under **recognition** every context starts at 1.0 and from the second step on λ_t = γ_t "
        "(eq. 15, the reference's `Responsibility.propagateToLibrary`). A run's outcome is the goal it reached "
        "first (or none) under each judgement; `outcome` reads `reached` or `failed`. Shares of the runs from "
        "each start, with 95 % bootstrap intervals.")
    d.table(AR.destinations(t, plan.goal_areas, seed=r.seed))
    d.h(3, "Reaching some goal")
    d.table(AR.reached_shares(t, seed=r.seed))
    own = x.own
    if own is not None and len(own):
        k, n = int(own["reached its goal"].sum()), int(own["runs"].sum())
        pairs = ", ".join(f"{b.start} → {b.goal}" for b in plan.behaviors)
        d.h(3, "Does the start pick its own behaviour's goal?")
        d.p(f"The goal of the behaviour demonstrated from each start ({pairs}) was reached in **{k} of {n}** runs "
            f"(overt by the path, covert by the imagined place). Why, from the log: the share of steps driven by "
            f"hypotheses from that behaviour's demonstrations (their provenance), in the first {AR.EARLY_S:g} s and "
            "after.")
        d.table(own)
    sett = x.settling
    step = x.step_seconds or STEP_SECONDS
    if sett is not None and len(sett):
        joined = t.merge(sett, on="trial_id")
        rows = []
        for (lam, mode), g in joined.groupby(["lambda_mode", "mode"], sort=False):
            ok = g["settle_s"].notna()
            rows.append({"λ mode": lam, "mode": mode, "runs": len(g), "settled": int(ok.sum()),
                         "settled after (s, median)": round(float(g.loc[ok, "settle_s"].median()), 2) if ok.any() else None,
                         "share of the run (median)": R_pct(float((g.loc[ok, "settle_s"] / (step * g.loc[ok, "n_steps_x"])).median()))
                         if ok.any() else "–",
                         "final context": ", ".join(f"{k}: {v}" for k, v in g["final_context"].fillna("tie").value_counts().items())})
        d.p("How fast γ settles: the time from which the most confident context stays the one the run ends on "
            "(settled: the run ends with one context on top).")
        d.table(pd.DataFrame(rows))


def R_pct(x: float) -> str:
    return "–" if x != x else f"{100 * x:.0f} %"


def section_recognition(d: Doc, x: ReportInputs) -> None:
    """recognize's results (docs/recognition.md), when the log holds them."""
    rec = x.recognition
    if rec is None:
        return
    from analysis import recognition as AR

    runs, st = rec
    d.h(2, "Recognising a behaviour while it is shown")
    d.p("Each demonstration is held out, a model is trained on the others and the held-out events are fed in order; "
        "γ (eq. 15) follows each context's prediction error. **Final accuracy**: the largest γ at the end is the "
        "true behaviour's; **steps right**: the share of steps where it is; **time to recognition**: the first step "
        "from which it stays right, as a share of the demonstration (never: 100 %); **right at 10 % / 25 %**: the "
        "largest γ is the true behaviour's at that share of the stream (early recognition: the final guess is nearly "
        "free, since the three behaviours start in different rooms). A tie names no behaviour. Targets (issue 21): "
        "final accuracy ≥ 11 of 12, median time to recognition ≤ 40 %. The σ marked best is chosen on the held-out "
        "results themselves, so its numbers are optimistic; `recognize --nested` chooses σ per held-out "
        "demonstration by an inner leave-one-out over the other eleven, and the targets are judged there.")
    tab = AR.sigma_table(runs, st)
    early = x.recognition_early
    if early is not None and len(early):
        tab = tab.merge(early, on=["learner", "σ"], how="left")
    show = tab.assign(**{"final accuracy": tab["final accuracy"].map(R_pct), "steps right": tab["steps right"].map(R_pct),
                         "median time to recognition": tab["median time to recognition"].map(R_pct)})
    d.table(show)
    for _, run in runs.iterrows():
        best = float(run["best_sigma"])
        b = tab[(tab["learner"] == run["learner"]) & tab["best"]]
        nest = AR.nested_of(run)
        if nest:
            n = nest["n"]
            ok = nest["final_right"] >= n - 1 and nest["median_recognition_fraction"] <= 0.4
            d.p(f"**{run['learner']}, nested σ** (no test-set selection): the inner leave-one-out chose "
                + ", ".join(f"σ = {float(k):g} in {v} of {n} folds" for k, v in sorted(nest["sigma_counts"].items(),
                                                                                     key=lambda kv: float(kv[0])))
                + f"; at each fold's own σ, {nest['final_right']} of {n} recognised at the end, median time to "
                  f"recognition {R_pct(nest['median_recognition_fraction'])}, right at "
                + ", ".join(f"{float(f):.0%}: {k} of {n}" for f, k in nest["right_at"].items())
                + f": accuracy and recognition targets **{'met' if ok else 'missed'}** at the nested σ.")
        elif len(b):
            d.p(f"**{run['learner']}**: σ chosen on the held-out results (no `--nested` run in this log), so the "
                "targets below are judged on the test set.")
        if len(b):
            b = b.iloc[0]
            ok = b["final right"] >= b["streams"] - 1 and b["median time to recognition"] <= 0.4
            d.p(f"**{run['learner']}** (`{run['recognition_id']}`, {run['seconds']:.0f} s): at the σ best on the held-out results, {best:g}, "
                f"{b['final right']} of {b['streams']} held-out demonstrations recognised at the end, median time to "
                f"recognition {R_pct(b['median time to recognition'])} of the demonstration "
                f"({b['median time to recognition (s)']:.1f} s): accuracy and recognition targets "
                f"**{'met' if ok else 'missed'}**; the whole recognize took {run['seconds']:.0f} s (target ≤ 180 s on 2 "
                "cores; `train_seconds` in `recognitions`).")
        d.p(f"Confusion at σ = {best:g} ({run['learner']}), true behaviour (rows) against the final guess:")
        d.table(AR.confusion_table(st, run["recognition_id"], best), index=True)
        nov = AR.sigma_table(runs[runs["recognition_id"] == run["recognition_id"]], st, kind="novel_overt")
        if len(nov):
            n = nov[np.isclose(nov["σ"], best)].iloc[0]
            d.p(f"Overt runs of the novel conditions ({n['streams']} runs, a model on all demonstrations, scored "
                f"against the goal's context that drove them): final {n['final right']} of {n['streams']}, "
                f"{R_pct(n['steps right'])} of steps; these routes recombine parts of two behaviours, so a switch of "
                "the largest γ along the way is expected, not an error.")
            d.table(AR.confusion_table(st, run["recognition_id"], best, kind="novel_overt"), index=True)
        tele = AR.sigma_table(runs[runs["recognition_id"] == run["recognition_id"]], st, kind="novel_teleop")
        if len(tele):
            n = tele[np.isclose(tele["σ"], best)].iloc[0]
            d.p(f"The teleoperator's drives along the novel routes ({n['streams']} drives, one per route, the model on "
                f"all demonstrations, scored against the context of the behaviour ending at the route's goal): final "
                f"{n['final right']} of {n['streams']}, {R_pct(n['steps right'])} of steps, median time to recognition "
                f"{R_pct(n['median time to recognition'])} ({n['median time to recognition (s)']:.1f} s); per route "
                f"at σ = {best:g} (never recognised: –):")
            per = AR.route_table(st, run["recognition_id"], best)
            d.table(per.assign(**{"steps right": per["steps right"].map(R_pct),
                                  "time to recognition": per["time to recognition"].map(R_pct),
                                  "time to recognition (s)": per["time to recognition (s)"].map(
                                      lambda v: "–" if v != v else f"{v:.2f}"),
                                  "final right": per["final right"].map({True: "yes", False: "no"})}))


def section_goalless_title(d: Doc, x: ReportInputs) -> None:
    from analysis import recognition as AR

    r, plan = x.results, x.plan
    run = r.run
    d.h(1, f"psl_repro report: {run.get('run_id') or 'run'}")
    d.p(f"λ mode **{', '.join(AR.lambda_modes(r.trials))}** (docs/recognition.md): no context is the goal, so the "
        "paper's claims, goal rates and distortions (which judge a goal) do not apply; this report shows where the "
        "robot goes from each start. Every number is computed from the run's log (`log.duckdb`).")
    facts = [f"learner **{run.get('learner', 'psl')}**"]
    facts += as_run_facts(run.get("settings") or {}, (r.model or {}).get("params") or {})
    facts += [f"profile **{run.get('profile', '?')}**, seed {run.get('seed', '?')}, {len(r.trials)} trials "
              f"({', '.join(f'{m}: {n}' for m, n in r.trials.groupby('mode').size().items())}) on map '{plan.name}'"]
    d.ul(facts)


def section_some_figures(d: Doc, x: ReportInputs) -> None:
    """The figures drawn that Figures 4-11's section does not show (goal-free logs, recognition)."""
    figures = x.figures
    names = [n for n in figures if n not in FIGURES + DIAGNOSTICS or x.goalless]
    names = [n for n in names if n not in DIAGNOSTICS]
    if not names:
        return
    d.h(2, "Figures" if x.goalless else "Recognition figures")
    for name in names:
        path, err = figures.get(name, (None, "not drawn"))
        d.img(path, CAPTIONS[name], err)


def section_figures(d: Doc, x: ReportInputs) -> None:
    r, figures = x.results, x.figures
    d.h(2, "Figures")
    caps = captions(r)
    try:
        links = explore_links(r)
    except Exception as exc:  # a link is a convenience: it must not lose the report
        links = {}
        print(f"report: explorer links not made ({type(exc).__name__}: {exc})")
    for name in FIGURES:
        path, err = figures.get(name, (None, "not drawn"))
        d.img(path, caps[name], err)
        if links.get(name):
            d.p("Explore these runs step by step (`python -m psl_repro explore --db log.duckdb`, then open): "
                + "; ".join(links[name]))


def section_coherence(d: Doc, x: ReportInputs) -> None:
    """Issue 37's instruments: what holds a covert reenactment together (ours; docs/coherence.md)."""
    from analysis import coherence as C

    c = getattr(x.results, "coherence", None)
    if c is None:
        return
    d.h(2, "Covert coherence (ours; docs/coherence.md)")
    if c.note:
        d.p(f"Not available: {c.note}.")
        return
    d.p("What holds a covert reenactment together, per start and per condition (analysis/coherence.py); "
        "docs/coherence.md varies the start, the demonstrations, the sensor and PSL's resolution and reports "
        "what each moves:")
    d.ul(C.describe(c))
    d.p("Per start:")
    d.table(C.printable(c.by_start))
    d.p("Per condition:")
    d.table(C.printable(c.by_condition))
    d.p(C.storage_line(c))
    path, err = x.figures.get("diag_coherence", (None, "not drawn"))
    d.img(path, CAPTIONS["diag_coherence"], err)


def section_reenactment(d: Doc, x: ReportInputs) -> None:
    """Can this learner reenact a route covertly? The comparison's row of this run (issue 31;
    analysis/reenactment.py), gathered into ``ReportInputs.reenactment`` for a gru run only."""
    row = x.reenactment
    if row is None:
        return
    from analysis import reenactment

    d.h(2, "Covert reenactment (one instrument for every learner)")
    d.p("A generated percept has no recorded source, so this run's imagined place (`place_x`, `place_y`) is the "
        "**sensory place estimate**: the pose of the demonstration step whose recorded percept the predicted one "
        "resembles most (the sensory classifier's membership; `models.summary_json` says `\"place_estimate\": "
        "\"sensory\"`). Covert runs judged by the dead-reckoned path, by that place, and as a **coherent "
        f"reenactment** (correct by the place, and no move of it over {reenactment.COHERENT_JUMP_M:g} m in one step "
        "before the goal); the share of the first 10 places in the start room; jumps (moves over 0.5 m) per run; "
        "the share of the covert percepts that resemble a recorded one (membership ≥ 0.6); "
        "the storage → TV runs' exit from the storage room (medians; Figure 10). docs/baselines.md compares PSL, "
        "kNN and the GRU at seeds 0-2 by the same measures.")
    d.table(reenactment.table([row]))


def section_ratings(d: Doc, x: ReportInputs) -> None:
    """The covert runs rated by eye (``explore --rate``, docs/explore.md "Rating"), when the log's
    side file holds any: each rater's outcome split beside the paper's, and Cohen's κ."""
    s = x.ratings
    if s is None:
        return
    from analysis import ratings as AR

    d.h(2, "Covert runs rated by eye")
    d.p(f"The paper identified each covert run's goal by eye from a plot of it (Section 7). "
        f"{len(s['raters'])} rater(s) did the same on this log's {s['deck']} covert runs with the blinded rating page "
        f"(`explore --rate RATER`; {s['records']} answers in `{Path(s['file']).name}`).")
    d.ul(AR.describe())
    d.table(s["split"])
    if len(s["kappa"]):
        d.p("Agreement, Cohen's κ with its 95 % bootstrap interval:")
        d.table(AR.kappa_text(s["kappa"]))


SECTIONS = [section_title, section_claims, section_hypotheses, section_goal_rates, section_times, section_agreement, section_places,
            section_storage, section_abbreviation, section_control, section_takeover, section_coherence, section_differences, section_model_and_run,
            section_figures, section_recognition, section_some_figures, section_reenactment, section_ratings]
#: a log of λ mode all or recognition (docs/recognition.md)
GOALLESS_SECTIONS = [section_goalless_title, section_lambda, section_recognition, section_model_and_run,
                     section_some_figures, section_ratings]
