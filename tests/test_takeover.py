"""The take-over diagnosis (analysis/takeover.py) and the authors' parent choice (docs/psl.md, row 14)."""

from __future__ import annotations

import json

import duckdb
import numpy as np
import pandas as pd
import pytest

from analysis import takeover as T
from psl_repro.psl import PSL
from psl_repro.psl.params import PSLParams


# ------------------------------------------------------------------ small pure rules
def test_turn_away_needs_the_dwell_or_the_end():
    d = np.array([0.1, 0.6, 0.6, 0.1, 0.7, 0.7, 0.7, 0.2])
    assert T.turn_away(d, 0.5, 3) == 4
    assert T.turn_away(d, 0.5, 4) is None
    assert T.turn_away(np.array([0.1, 0.2, 0.9, 0.9]), 0.5, 20) == 2  # off route to the end of the run
    assert T.turn_away(np.zeros(5), 0.5, 2) is None


def test_verdict_order():
    assert T.verdict(False, 1.0, 1.0) == "stopped on the route"
    assert T.verdict(True, 0.9, 0.6) == "lost (fallback)"
    assert T.verdict(True, 0.5, 0.0) == "taken over"
    assert T.verdict(True, 0.4, 0.0) == "left the route (own hypotheses)"


def test_takeover_onset_is_the_start_of_the_last_mostly_other_stretch():
    own, other = 1, 2
    origin = {own: "A", other: "B"}
    src = np.array([own] * 6 + [other] * 6, dtype=float)
    fb = np.zeros(12, bool)
    # trailing windows of 2 steps: mostly B from step 6 on (step 6's window holds one A, one B)
    assert T.takeover_onset(fb, src, origin, "A", 12, span=2) == 5
    assert T.takeover_onset(fb, src[::-1].copy(), origin, "A", 12, span=2) is None
    # fallback steps draw nothing: they neither make nor break a stretch
    fb2 = fb.copy()
    fb2[8] = True
    assert T.takeover_onset(fb2, src, origin, "A", 12, span=2) == 5


# ------------------------------------------------------------------ the parent choice (row 14)
def _forest(choice: str) -> PSL:
    """Roots r0 (0.00), r1 (0.10); r1's child (id 2) made before r0's child (id 3); one hypothesis
    with the same target on each node, every one qualifying for the history below."""
    psl = PSL(PSLParams(widths=(1.0,), parent_choice=choice), ["A"])
    r0 = psl._add_node(np.array([0.0]), -1)
    r1 = psl._add_node(np.array([0.1]), -1)
    c1 = psl._add_node(np.array([0.0]), r1)
    c0 = psl._add_node(np.array([0.05]), r0)
    for node in (r0, r1, c1, c0):
        psl._add_hypothesis(node, np.array([1.0]), -1, 0, (0, 1))
    return psl


@pytest.mark.parametrize("history, best, last", [
    # one event: roots r0 (alpha 0.98) and r1 (0.92); best: r0's, last: r1's (the later root)
    ([[0.02]], 0, 1),
    # two events: r0's child alpha min(0.98, 0.95), r1's child min(0.92, 1.0); best: r0's child
    # (hypothesis 3); last: r1's child (hypothesis 2), since depth-first order visits r0's subtree
    # first, though r0's child has the higher id
    ([[0.0], [0.02]], 3, 2),
])
def test_parent_choice_best_against_the_authors_last(history, best, last):
    for choice, want in (("best", best), ("last", last)):
        psl = _forest(choice)
        m = psl.match(np.array(history))
        cand = np.flatnonzero(m.alpha >= 0.9)
        assert m.ids[psl._parent_of(m, cand, 0)] == want, choice


def test_parent_choice_last_takes_the_newest_hypothesis_of_a_node():
    psl = _forest("last")
    psl._add_hypothesis(0, np.array([1.0]), -1, 0, (0, 2))  # a second one on r0: id 4
    m = psl.match(np.array([[0.02]]))
    # r1 comes after r0 in depth-first order, so r1's hypothesis (id 1) still wins among roots
    assert m.ids[psl._parent_of(m, np.flatnonzero(m.alpha >= 0.9), 0)] == 1
    m = psl.match(np.array([[-0.05]]))  # r1 no longer qualifies (alpha 0.85)
    assert m.ids[psl._parent_of(m, np.flatnonzero(m.alpha >= 0.9), 0)] == 4


def test_parent_choice_in_the_params_json():
    assert PSLParams(widths=(1.0,)).parent_choice == "last"  # the default: the authors' trainer's
    best = PSLParams(widths=(1.0,), parent_choice="best")
    assert "parent_choice" not in json.loads(best.to_json())  # files of ours stay as they were
    assert PSLParams.from_json(best.to_json()).parent_choice == "best"
    last = PSLParams(widths=(1.0,), parent_choice="last")
    assert PSLParams.from_json(last.to_json()) == last
    with pytest.raises(ValueError, match="parent_choice"):
        PSLParams(widths=(1.0,), parent_choice="first")


def test_parent_choice_changes_training_only_where_candidates_tie_in_length():
    rng = np.random.default_rng(0)
    base = np.cumsum(rng.normal(size=(120, 2)) * 0.2, axis=0)
    demos = [(c, base + rng.normal(size=base.shape) * 0.1) for c in "AB" for _ in range(2)]
    libs = {}
    for choice in ("best", "last"):
        p = PSL(PSLParams.text(widths=(1.0, 1.0), parent_choice=choice), ["A", "B"], random_state=1)
        p.fit(demos, 3)
        libs[choice] = p
    a, b = libs["best"]._hyp_parent.a, libs["last"]._hyp_parent.a
    n = min(len(a), len(b))
    assert (a[:n] != b[:n]).any()  # the rule matters on data with shared views
    for p in libs.values():  # and a parent is always one length shorter
        lengths = p.hypothesis_lengths()
        par = p._hyp_parent.a
        assert (lengths[par >= 0] == lengths[par[par >= 0]] + 1).all()


# ------------------------------------------------------------------ on a real log
def test_powers_recomputed_from_the_log_match_the_run(quick_log):
    """The recomputation follows the run: at every step of an overt trial the matching set has the
    logged size and holds the drawn hypothesis."""
    from analysis import data
    from psl_repro.config import logged_trial_settings
    from psl_repro.demos.record import load_demos

    con = duckdb.connect(str(quick_log), read_only=True)
    try:
        model = T._model(con, load_demos(con))
        assert model is not None
        tid = int(con.execute("SELECT min(trial_id) FROM trials WHERE mode = 'overt'").fetchone()[0])
        steps = con.execute("SELECT step, u_lin, u_ang, fallback, n_matching, hypothesis_id FROM trial_events "
                            "WHERE trial_id = ? ORDER BY step", [tid]).df()
        laser = data.laser(con, tid)
        lam = T._lam(con, tid, model.contexts)
        ev = T._events(steps, laser, logged_trial_settings(con))
        for t in range(0, len(steps), 7):
            counts, power, each = model.step(ev, t, lam)
            assert len(each["ids"]) == steps["n_matching"].iloc[t]
            # C_C(h) read once per model, and the one-bincount split: the per-step computation's bits
            w = model.psl.context_confidence(each["ids"]) * lam[None, :]
            assert np.array_equal(model.confidence[each["ids"]] * lam[None, :], w)
            tot = w.sum(axis=1, keepdims=True)
            part = each["power"][:, None] * np.divide(w, tot, out=np.zeros_like(w), where=tot > 0)
            org, ok = each["origin"], each["origin"] >= 0
            cols = [np.bincount(org[ok], weights=part[ok, j], minlength=len(model.contexts))
                    for j in range(part.shape[1])]
            assert np.array_equal(np.stack(cols, axis=1), each["by_record"])
            h = steps["hypothesis_id"].iloc[t]
            if pd.notna(h):
                assert int(h) in set(each["ids"].tolist())
                assert power.sum() > 0
    finally:
        con.close()


def test_diagnose_a_quick_log(quick_log, tmp_path):
    """On a connection open for writing too, as run-all's report holds it (the model is read
    through that connection's log, not by opening the file again)."""
    import shutil

    from psl_repro import eventlog

    for f in ("log.duckdb", "model.npz"):
        shutil.copy(quick_log.parent / f, tmp_path / f)
    con = eventlog.open_log(tmp_path / "log.duckdb")
    try:
        d = T.diagnose(con)
    finally:
        con.close()
    assert d["available"] and d["model"]
    runs = d["runs"]
    if len(runs):
        assert set(runs["verdict"]) <= set(T.VERDICTS)
        assert (runs["recompute_mismatches"].fillna(0) == 0).all()
        assert set(d["routes"]) == set(runs["behavior"])
        share = runs["drawn_other"].dropna()
        assert ((share >= 0) & (share <= 1)).all()


def test_check_trials_are_the_check(default_plan, default_demos):
    from psl_repro.config import psl_params
    from psl_repro.verification import check_trials, verify_behavior

    b = next(b for b in default_plan.behaviors if b.name == "GoOut")
    v = verify_behavior(default_plan, b, default_demos, 1, 0, 1, params=psl_params())
    rows = [r.row for r in check_trials(default_plan, b, default_demos, 1, 0, 1, params=psl_params(), places=True)]
    assert sum(r["outcome"] == "correct" for r in rows) == v.correct
    assert sum(r["fallback_steps"] for r in rows) / sum(r["n_steps"] for r in rows) == pytest.approx(v.fallback_share)


def test_a_logged_check_run_is_diagnosed_as_its_rerun(default_plan, default_demos):
    """The check keeps its failed runs (verification.failed_run, through JSON in the log's meta);
    the diagnosis of the logged steps is the rerun's, value for value."""
    import json

    from psl_repro.config import psl_params
    from psl_repro.verification import check_trials, failed_run

    b = next(b for b in default_plan.behaviors if b.name == "GoOut")
    res = next(iter(check_trials(default_plan, b, default_demos, 1, 0, 1, params=psl_params(), places=True)))
    route = T.Route.of(default_demos, b.name)
    origin = {d.demo_id: d.context for d in default_demos}
    logged = json.loads(json.dumps(failed_run(0, res)))
    assert logged["outcome"] == res.row["outcome"] and logged["repetition"] == 0
    st = T.logged_check_steps(logged)
    a = T.run_diagnosis(st, np.zeros((len(st), 0)), route, origin, None, None, {})
    b_ = T.run_diagnosis(T.rerun_check_steps(res), np.asarray(res.events["laser"], float), route, origin, None, None, {})
    assert a.keys() == b_.keys()
    for k in a:
        assert a[k] == b_[k] or (a[k] != a[k] and b_[k] != b_[k]), k  # NaN as NaN
