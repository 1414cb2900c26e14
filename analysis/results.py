"""Every statistic of the report, computed from a log connection in one call."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import pandas as pd

from analysis import data, distortions, metrics, paper
from analysis.text import JUDGEMENT_LABELS, p_text, pct, pct_ci  # noqa: F401 (re-exported)
from psl_repro.outcomes import Outcome


@dataclass
class Results:
    trials: pd.DataFrame
    rates_mode: pd.DataFrame
    rates_mode_sensory: pd.DataFrame
    rates_condition: pd.DataFrame
    rates_condition_sensory: pd.DataFrame
    times_condition: pd.DataFrame
    times_mode: pd.DataFrame
    time_test: dict
    time_test_correct: dict
    agreement: pd.DataFrame
    crosstabs: dict
    end_reasons: pd.DataFrame
    control: pd.DataFrame
    storage: dict
    abbreviation: dict
    model: dict
    run: dict
    seed: int
    notes: list = field(default_factory=list)
    judged: dict = field(default_factory=dict)  # judgement -> goal_rates by mode
    judged_condition: dict = field(default_factory=dict)  # judgement -> goal_rates by mode and condition
    time_tests_judged: dict = field(default_factory=dict)  # judgement -> {"reached": ttests, "correct": ttests}
    places: dict = field(default_factory=dict)  # distortions.place_diagnostics
    losses: pd.DataFrame = field(default_factory=pd.DataFrame)  # lost_match.from_log: first loss per overt run
    control_conditions: pd.DataFrame = field(default_factory=pd.DataFrame)  # lost_match.control_by_condition
    verifications: pd.DataFrame = field(default_factory=pd.DataFrame)  # the demonstration check's rows
    time_test_all: dict = field(default_factory=dict)  # metrics.duration_tests: the paper's sample (Section 7.1)
    claims: list = field(default_factory=list)  # analysis.claims.compute: one row per claim of Sections 7, 7.1, 8
    takeover: dict = field(default_factory=dict)  # analysis.takeover.diagnose: lost runs of the demonstrated conditions
    coherence: Any = None  # analysis.coherence.compute: the covert-coherence instruments (docs/coherence.md)

    @property
    def has_trials(self) -> bool:
        return len(self.trials) > 0


#: the parts of :func:`figure_parts`, in the order it computes them
PARTS = ("storage", "abbreviation", "losses", "coherence", "takeover")


def compute_part(key: str, con, plan, learned=None, has_trials: bool = True):
    """One part of :func:`figure_parts` (PARTS) from the log: the report's ``Early`` computes the
    ones it can beside the trials the same way. ``has_trials``: the log holds trials (without,
    the first losses are empty and there is no coherence)."""
    from analysis import coherence, lost_match, takeover

    if key == "storage":
        return distortions.storage_room(con, plan=plan)
    if key == "abbreviation":
        return distortions.abbreviation(con, plan=plan)
    if key == "losses":
        return lost_match.from_log(con) if has_trials else pd.DataFrame()
    if key == "coherence":
        return coherence.compute(con, plan) if has_trials else None
    if key == "takeover":
        return takeover.diagnose_or_why(con, learned)
    raise KeyError(f"no figure part {key!r} (parts: {', '.join(PARTS)})")


def figure_parts(con, tr: pd.DataFrame | None = None, plan=None, ready=None, learned=None,
                 done: dict | None = None) -> dict:
    """The parts of :func:`compute` that figures draw (the floor plan, storage room, abbreviation,
    first losses), on their own: the report computes them first and draws those figures while the
    rest is computed, then hands them to compute (docs/performance.md, Report). ``ready(key, part)``,
    if given, is called as each part is done (the storage room first: Figure 10 draws longest).
    ``learned``: the trial context the log's trials ran with, when the caller holds it (run-all):
    the take-over's diagnosis then does not load the model file again (analysis.takeover._model).
    ``done``: parts already computed from this log (by key), handed over as they are."""
    from analysis import takeover

    tr = data.trials(con) if tr is None else tr
    plan = data.plan_from_log(con) if plan is None else plan  # read once for every part
    ready = ready or (lambda key, part: None)
    model = {"learned": learned}

    def load():  # before the abbreviation, which then uses the compiled kernels the model loads
        if model["learned"] is None and len(tr):  # (the same bits; docs/performance.md, Report)
            try:
                model["learned"] = takeover.learned_context(con)
            except Exception:  # the diagnosis loads it again and names the error
                pass

    got = {"plan": plan}
    for key in PARTS:
        if done and key in done:
            got[key] = done[key]
        else:
            if key in ("abbreviation", "takeover"):
                load()
            got[key] = compute_part(key, con, plan, model["learned"], has_trials=bool(len(tr)))
        ready(key, got[key])
    return {k: got[k] for k in ("plan", "storage", "abbreviation", "losses", "takeover", "coherence")}


def compute(con, seed: int = metrics.DEFAULT_SEED, parts: dict | None = None, ready=None) -> Results:
    """Every statistic of the report; ``parts``: figure_parts of the same log, if already computed.
    ``ready("judged", {"seed", "judged", "judged_condition"})``, if given, is called as soon as the
    goal rates under every judgement are done (Figure 7 draws them while the rest is computed)."""
    from analysis import claims, install_views  # claims needs verdicts, which needs this module

    data.check_log(con)
    install_views(con)
    tr = data.trials(con)
    step = data.step_seconds(con)
    by_cond = ("mode", "condition")
    end = (tr.groupby(["mode", "end_reason"]).size().unstack(fill_value=0)
           .reindex([m for m in metrics.MODES if m in set(tr["mode"])]) if len(tr) else pd.DataFrame())
    control = pd.DataFrame([{
        "mode": m, "runs": len(g), "steps": int(g["n_steps"].sum()),
        "fallback_steps": int(g["fallback_steps"].sum()),
        "fallback_share": g["fallback_steps"].sum() / max(1, g["n_steps"].sum()),
        "runs_with_collisions": int((g["n_collisions"] > 0).sum()),
        "collision_steps": int(g["n_collisions"].sum()),
        "no_prediction_at_start": int(((g["end_reason"] == "no_prediction") & (g["n_steps"] <= 1)).sum()),
        "no_prediction_first_two": int(((g["end_reason"] == "no_prediction") & (g["n_steps"] <= 2)).sum()),
    } for (m,), g in metrics._ordered_groups(tr, ("mode",))])
    parts = figure_parts(con, tr) if parts is None else parts
    storage, abbreviation = parts["storage"], parts["abbreviation"]
    judged = metrics.judged_rates(tr, ("mode",), seed=seed) if len(tr) else {}
    judged_condition = metrics.judged_rates(tr, by_cond, seed=seed) if len(tr) else {}
    if ready is not None:
        ready("judged", {"seed": seed, "judged": judged, "judged_condition": judged_condition})

    def rates(by, judgement: str) -> pd.DataFrame:  # judged_rates' frame: the same call, bootstrapped once
        done = judged if by == ("mode",) else judged_condition
        return done[judgement].copy() if done else metrics.goal_rates(tr, by, outcome=metrics.JUDGEMENTS[judgement][0],
                                                                      seed=seed)

    return Results(
        trials=tr,
        rates_mode=rates(("mode",), "path"),
        rates_mode_sensory=rates(("mode",), "sensory"),
        rates_condition=rates(by_cond, "path"),
        rates_condition_sensory=rates(by_cond, "sensory"),
        times_condition=metrics.execution_times(tr, by_cond),
        times_mode=metrics.execution_times(tr, ("mode",)),
        time_test=metrics.time_tests(tr),
        time_test_correct=metrics.time_tests(tr, outcomes=(Outcome.CORRECT,)),
        agreement=metrics.classifier_agreement(tr, seed=seed),
        crosstabs={m: metrics.outcome_crosstab(tr, m) for m in metrics.MODES},
        end_reasons=end,
        control=control,
        storage=storage,
        abbreviation=abbreviation,
        time_test_all=metrics.duration_tests(tr, step) if len(tr) else {},
        claims=claims.compute(tr, storage, abbreviation, seed, facts=claims.log_facts(con) if len(tr) else None,
                              step_seconds=step),
        model=data.model_facts(con),
        run=data.run_facts(con),
        seed=seed,
        judged=judged,
        judged_condition=judged_condition,
        time_tests_judged={j: {Outcome.REACHED: metrics.time_tests(tr, judgement=j),
                               Outcome.CORRECT: metrics.time_tests(tr, (Outcome.CORRECT,), judgement=j)}
                           for j in metrics.JUDGEMENTS} if len(tr) else {},
        places=distortions.place_diagnostics(con, plan=parts["plan"]),
        **_control(con, tr, parts["losses"], parts["plan"]),
        takeover=parts.get("takeover", {}),
        coherence=parts.get("coherence"),
    )


def _control(con, tr, losses: pd.DataFrame, plan) -> dict:
    """Overt control facts (docs/world.md): first losses, per-condition control, the demonstration check."""
    from analysis import lost_match

    room_of = plan.room_of
    per_cond = lost_match.control_by_condition(tr, losses, room_of) if len(tr) else pd.DataFrame()
    ver = con.execute("SELECT behavior, runs, correct, fallback_share, collisions, passed, epochs FROM "
                      "demo_verifications ORDER BY rowid").df() if _has_table(con, "demo_verifications") else pd.DataFrame()
    return {"losses": losses, "control_conditions": per_cond, "verifications": ver}


def _has_table(con, name: str) -> bool:
    return bool(con.execute("SELECT count(*) FROM information_schema.tables WHERE table_name = ?", [name]).fetchall()[0][0])


# ------------------------------------------------------------------ text tables


def rates_table(r: Results) -> pd.DataFrame:
    """Per mode and outcome: ours under each judgement beside the paper's. Overt runs are
    judged by their true path; their place and sensory columns validate those judgements."""
    rows = []
    for _, row in r.rates_mode.iterrows():
        m = row["mode"]
        for o in metrics.OUTCOMES:
            out = {"mode": m, "outcome": o, "runs": int(row["n"])}
            for j, df in r.judged.items():
                g = df[df["mode"] == m].iloc[0]
                out["path (overt: true, covert: dead-reckoned)" if j == "path" else JUDGEMENT_LABELS[j]] = \
                    pct_ci(g[o], g[f"{o}_lo"], g[f"{o}_hi"])
            out["paper"] = pct(paper.GOAL_RATES.get(m, {}).get(o))
            rows.append(out)
    return pd.DataFrame(rows)


def covert_rates_table(r: Results) -> pd.DataFrame:
    """Covert runs: one row per judgement with its correct / other goal / failed split, and
    its distance (sum of |ours - paper| over the three outcomes) to the paper's split."""
    rows = []
    for j, df in r.judged.items():
        g = df[df["mode"] == "covert"]
        if not len(g):
            continue
        g = g.iloc[0]
        rows.append({"judgement": JUDGEMENT_LABELS[j], "runs": int(g["n"]),
                     **{o.replace("_", " "): pct_ci(g[o], g[f"{o}_lo"], g[f"{o}_hi"]) for o in metrics.OUTCOMES},
                     "distance to paper": f"{100 * metrics.distance_to(g, paper.GOAL_RATES['covert']):.0f} points"})
    rows.append({"judgement": "paper (by eye, Section 7)", "runs": paper.REPETITIONS * paper.N_CONDITIONS,
                 **{o.replace("_", " "): pct(paper.GOAL_RATES["covert"][o]) for o in metrics.OUTCOMES},
                 "distance to paper": "–"})
    return pd.DataFrame(rows)


def condition_table(r: Results, judgement: str = "path") -> pd.DataFrame:
    """Rates per condition; overt rows by the true path, covert rows by ``judgement``."""
    cov = r.judged_condition.get(judgement, r.rates_condition)
    src = pd.concat([r.rates_condition[r.rates_condition["mode"] != "covert"], cov[cov["mode"] == "covert"]])
    rows = []
    for _, row in src.iterrows():
        rows.append({"condition": row["condition"], "mode": row["mode"], "runs": int(row["n"]),
                     **{o: pct_ci(row[o], row[f"{o}_lo"], row[f"{o}_hi"]) for o in metrics.OUTCOMES}})
    return pd.DataFrame(rows)


def places_table(r: Results) -> pd.DataFrame:
    """The imagined-place diagnostics per mode (analysis.distortions.place_diagnostics)."""
    pl = r.places
    if not pl.get("available"):
        return pd.DataFrame()
    rows = []
    for _, q in pl["pooled"].iterrows():
        rows.append({"mode": q["mode"], "runs": int(q["runs"]),
                     "gap median (m)": f"{q['gap_median']:.2f}", "gap 90th pct (m)": f"{q['gap_p90']:.1f}",
                     "back-jumps per run (median)": f"{q['back_jumps_median']:.0f}",
                     "forward jumps per run (median)": f"{q['forward_jumps_median']:.0f}",
                     "n_matching at back-jumps / elsewhere": f"{q['n_matching_at_back_jumps']:.0f} / {q['n_matching_elsewhere']:.0f}",
                     "Spearman ρ (p), back-jumps/s vs n_matching": f"{q['rho_back_jumps_matching']:.2f} ({p_text(q['rho_p'])})",
                     "runs parting ways": int(q["part_ways_runs"]),
                     "parting after (s, median)": "–" if pd.isna(q["part_ways_s_median"]) else f"{q['part_ways_s_median']:.1f}"})
    return pd.DataFrame(rows)


def time_table(r: Results) -> pd.DataFrame:
    """The overt-against-covert t-tests of times. First the paper's sample (Section 7.1: the
    durations of all runs, no judgement needed), with the paper's p beside it; then ours, per
    covert judgement, over the runs that reached a goal and the correct-goal runs only."""
    def row(judged, label, t, ref):
        way = "–" if pd.isna(t["mean_a"]) or pd.isna(t["mean_b"]) else (
            "covert longer" if t["mean_b"] > t["mean_a"] else "covert shorter")
        return {"covert judged by": judged, "runs": label, "overt n": t["n_a"],
                "overt mean ± sd (s)": f"{t['mean_a']:.1f} ± {t['sd_a']:.1f}", "covert n": t["n_b"],
                "covert mean ± sd (s)": f"{t['mean_b']:.1f} ± {t['sd_b']:.1f}", "direction": way,
                "Student t (df)": f"{t['student_t']:.2f} ({t['student_df']:.0f})", "Student p": p_text(t["student_p"]),
                "Welch t (df)": f"{t['welch_t']:.2f} ({t['welch_df']:.1f})", "Welch p": p_text(t["welch_p"]),
                "paper": ref}
    rows = []
    if r.time_test_all:
        rows.append(row("– (durations)", "all runs (the paper's sample)", r.time_test_all,
                        f"p < {paper.TIME_TEST_P_BELOW}"))
    tests = r.time_tests_judged or {"path": {Outcome.REACHED: r.time_test, Outcome.CORRECT: r.time_test_correct}}
    for j, tt in tests.items():
        for label, t in (("reached any goal (ours)", tt[Outcome.REACHED]), ("correct goal only (ours)", tt[Outcome.CORRECT])):
            rows.append(row(JUDGEMENT_LABELS[j], label, t, "–"))
    return pd.DataFrame(rows)


def agreement_table(r: Results) -> pd.DataFrame:
    a = r.agreement.copy()
    return pd.DataFrame({"mode": a["mode"], "runs": a["n"], "agree": a["agree"],
                         "agreement": [pct_ci(x, lo, hi) for x, lo, hi in zip(a["fraction"], a["fraction_lo"], a["fraction_hi"])],
                         "goal by path only": a["path_only"], "goal by sensory only": a["sensory_only"]})


def storage_table(r: Results, key: str = "tests") -> pd.DataFrame:
    s = r.storage
    if not s.get("available"):
        return pd.DataFrame()
    rows = []
    for _, t in s[key].iterrows():
        ex = s["exits"][s["exits"]["mode"] == t["mode"]]["exit_s"] if key != "tests_all_starts" else pd.Series(dtype=float)
        ref = paper.STORAGE_DELTA_P.get(t["mode"])
        rows.append({"mode": t["mode"], "runs": int(t["runs_paired"]),
                     "exit from room, median [95 %] (s)": _median_ci_text(ex, r.seed),
                     "δ in room": f"{t['delta_in']:.3f}", "δ elsewhere": f"{t['delta_out']:.3f}",
                     "direction": "–" if pd.isna(t["delta_in"]) or pd.isna(t["delta_out"]) else
                                  ("larger in room" if t["delta_in"] > t["delta_out"] else "smaller in room"),
                     "paired t p (runs)": p_text(t["paired_p"]), "Welch p (steps)": p_text(t["welch_p"]),
                     "paper p": (f"{ref[0]} {ref[1]}" + (", larger in room" if ref[0] == "<" else ", no difference"))
                                if ref and key != "tests_all_starts" else "–"})
    return pd.DataFrame(rows)


def _median_ci_text(x, seed) -> str:
    """One robust statistic for times throughout (issue 17, item 9): the median with its bootstrap interval."""
    x = pd.Series(x, dtype=float).dropna()
    if not len(x):
        return "–"
    m, lo, hi = metrics.difference_ci(x, None, "median", seed=seed)
    return (f"{m:.1f} [{lo:.1f}, {hi:.1f}]" if pd.notna(lo) else f"{m:.1f}") + f" (n={len(x)})"


def claims_table(r: Results) -> pd.DataFrame:
    from analysis import claims

    return claims.table(r.claims)


def window_table(r: Results) -> pd.DataFrame:
    """δ over the paper's windows (Section 7.1: 0 < t < 4 s overt, 0 < t < 7.5 s covert), per mode."""
    s = r.storage
    if not s.get("available"):
        return pd.DataFrame()
    w = distortions.window_means(s["steps"], paper.DELTA_WINDOWS_S)
    rows = []
    for mode in metrics.MODES:
        x = w.loc[w["mode"] == mode, "mean"].dropna()
        m, lo, hi = metrics.difference_ci(x, None, "mean", seed=r.seed)
        rows.append({"mode": mode, "window": f"0 < t < {paper.DELTA_WINDOWS_S[mode]:g} s", "runs": len(x),
                     "mean δ [95 %]": "–" if pd.isna(m) else f"{m:.3f}" + (f" [{lo:.3f}, {hi:.3f}]" if pd.notna(lo) else "")})
    return pd.DataFrame(rows)


def matching_table(r: Results, seconds: int = 10) -> pd.DataFrame:
    """Mean number of matching hypotheses per second of the storage-room runs, covert against
    overt (Figure 10C, D), over the first ``seconds`` seconds."""
    s = r.storage
    if not s.get("available"):
        return pd.DataFrame()
    st = s["steps"]
    st = st[st["t"] < seconds].assign(second=lambda d: (d["t"] // 1).astype(int))
    tab = st.groupby(["mode", "second"])["n_matching"].mean().unstack()
    tab = tab.reindex([m for m in metrics.MODES if m in tab.index])
    tab.columns = [f"{c}–{c + 1} s" for c in tab.columns]
    return tab.round(0).astype("Int64").reset_index()


def percepts_table(r: Results) -> pd.DataFrame:
    """What the storage-room runs' percepts did at the start, per mode (medians over runs)."""
    s = r.storage
    if not s.get("available") or "percepts" not in s:
        return pd.DataFrame()
    rows = []
    for mode in metrics.MODES:
        g = s["percepts"][s["percepts"]["mode"] == mode]
        if not len(g):
            continue
        rows.append({"mode": mode, "runs": len(g),
                     f"matching, first {distortions.START_S:g} s": f"{g['matching_start'].median():.0f}",
                     "matching, pose in room": f"{g['matching_in_room'].median():.0f}",
                     f"place in room, first {distortions.FIRST_STEPS} steps": pct(g["place_in_room_first"].median()),
                     "place last in room (s)": f"{g['place_last_in_room_s'].median():.1f}",
                     f"place jumps per s, first {distortions.START_S:g} s": f"{g['jumps_per_s_start'].median():.1f}"})
    return pd.DataFrame(rows)


def print_tables(r: Results, say=print) -> None:
    if r.claims:
        say("claims of Sections 7, 7.1 and 8:")
        say(claims_table(r)[["claim", "§", "paper", "ours (95 % interval)", "verdict"]].to_string(index=False))
        say("")
    say(f"goal-reach rates (95 % bootstrap intervals, seed {r.seed}); paper: overt {paper.rate_text('overt')}, "
        f"covert {paper.rate_text('covert')}")
    say(rates_table(r).to_string(index=False))
    say("\ncovert runs, three judgements against the paper:")
    say(covert_rates_table(r).to_string(index=False))
    say("\nper condition (overt: true path; covert: imagined place):")
    say(condition_table(r, "place").to_string(index=False))
    say(f"\nexecution times, overt against covert per covert judgement, two-tailed (paper: p < {paper.TIME_TEST_P_BELOW}):")
    say(time_table(r).to_string(index=False))
    say("\nclassifier agreement (path-based against sensory goal):")
    say(agreement_table(r).to_string(index=False))
    st = storage_table(r)
    say(f"\nstorage-room distortion ({r.storage.get('condition')}; δ of the most confident context):")
    say(st.to_string(index=False) if len(st) else f"  not available: {r.storage.get('note')}")
    if len(st):
        say("  with δ of the goal context instead:")
        say(storage_table(r, "tests_goal_context").to_string(index=False))
    a = r.abbreviation
    say(f"\n{a.get('condition')} abbreviation:")
    if a.get("available"):
        for line in abbreviation_lines(r):
            say("  " + line)
    else:
        say(f"  not available: {a.get('note')}")
    pt = places_table(r)
    if len(pt):
        say("\nimagined-place track:")
        say(pt.to_string(index=False))
    m = r.model
    if m:
        roots = "" if m.get("n_roots") is None else f"{m['n_roots']} roots, "
        say(f"\nmodel {m['model_id']}: {m['n_hypotheses']} hypotheses, {roots}mean length "
            f"{m['mean_length']:.2f}, {m['epochs']} epochs in {m['train_seconds']:.1f} s; per context "
            f"{m['hypotheses_per_context']}")
    say("\ncontrol: " + "; ".join(f"{c['mode']}: {100 * c['fallback_share']:.0f} % fallback steps, "
                                  f"{c['runs_with_collisions']} runs with collisions, "
                                  f"{c['no_prediction_first_two']} runs without a prediction in their first two steps"
                                  for _, c in r.control.iterrows()))


def abbreviation_lines(r: Results) -> list[str]:
    a = r.abbreviation
    runs = a["runs"]
    out = []
    for mode in metrics.MODES:
        g = runs[runs["mode"] == mode]
        if not len(g):
            continue
        on = g.dropna(subset=["onset_s"])
        sk = g.dropna(subset=["skip_s"])
        line = (f"{mode}: {len(on)} of {len(g)} runs reach elevator-approach percepts (membership ≥ "
                f"{distortions.THRESHOLD} for {distortions.DWELL} steps)")
        if len(on):
            line += (f", at {on['onset_s'].median():.1f} s (median), with the "
                     f"{'reconstructed' if mode == 'covert' else 'true'} pose a median {on['onset_goal_dist'].median():.1f} m "
                     "from the elevator")
        out.append(line + ".")
        if len(sk):
            rooms = sk["skip_from_room"].fillna("outside every room").value_counts()
            out.append(f"{mode}: {len(sk)} of {len(g)} runs skip ahead along the {a['behavior']} route by more than "
                       f"{distortions.SKIP_M} m (median {sk['skip_m'].median():.1f} m); the skip begins at "
                       f"({sk['skip_from_x'].median():.1f}, {sk['skip_from_y'].median():.1f}) m (median), "
                       f"in {', '.join(f'{k} ({v})' for k, v in rooms.items())}, at {sk['skip_s'].median():.1f} s, "
                       f"and lands at ({sk['skip_to_x'].median():.1f}, {sk['skip_to_y'].median():.1f}) m."
                       + (" The real robot cannot jump: in overt runs a skip marks percepts that look alike at two "
                          "places of the route, which the next real scans correct." if mode == "overt" else ""))
        else:
            out.append(f"{mode}: no run skips ahead along the route by more than {distortions.SKIP_M} m.")
    from analysis import claims

    gt = {m: claims._goal_times(r.trials, m, a["condition"]) for m in metrics.MODES}
    if all(len(v) for v in gt.values()):
        out.append(f"Time the correct goal was first reached in the correct {a['condition']} runs (overt true path, covert "
                   f"imagined place), median [95 %]: overt {_median_ci_text(gt['overt'], r.seed)} s, covert "
                   f"{_median_ci_text(gt['covert'], r.seed)} s (the paper's typical runs: overt "
                   f"{paper.ELEVATOR_TOTAL_S['overt']:g} s, covert {paper.ELEVATOR_TOTAL_S['covert']:g} s).")
    out.append("A jump ahead counts as the paper's lost segment only when it is covert-specific and the covert runs are "
               "shorter (claims table): a detector that also fires on overt runs finds percepts that look alike, not "
               "a segment the simulation lost.")
    return out
