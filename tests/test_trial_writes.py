"""Trials written together (eventlog.write_trials, experiment.run_trials): each trial whole,
a batch all or nothing, and the finished trials of a run that stops written first
(docs/failure.md, "What a crash leaves behind")."""

from __future__ import annotations

import duckdb
import numpy as np
import pytest

from psl_repro import eventlog
from psl_repro import experiment as X
from psl_repro.outcomes import Outcome
from psl_repro.trials.runner import TrialResult, _Log

CONTEXTS = ("A", "B")


def _result(trial_id: int, n: int, reached: str | None) -> TrialResult:
    """A trial's columns as the runner returns them (the runner's own buffers), with a
    goal or none: a None column is typed null in Arrow, which a batch must reconcile."""
    log = _Log(n, CONTEXTS)
    log.u_lin[:n] = 0.1 * trial_id
    ev, sig = log.columns(trial_id, n, CONTEXTS, None)
    row = dict.fromkeys(eventlog.columns("trials"))
    row.update(trial_id=trial_id, mode="overt", n_steps=n, reached_goal=reached, wall_seconds=0.0,
               outcome=Outcome.CORRECT if reached else Outcome.FAILED,
               goal_time_s=1.5 if reached else None)
    return TrialResult(row, ev, sig)


def _con(tmp_path):
    con = duckdb.connect(str(tmp_path / "log.duckdb"))
    eventlog.create_schema(con)
    return con


def test_a_batch_writes_every_trial_whole(tmp_path):
    con = _con(tmp_path)
    rs = [_result(0, 4, "kitchen"), _result(1, 3, None), _result(2, 5, None)]
    eventlog.write_trials(con, [(r.row, r.events, r.signals) for r in rs])
    assert con.execute("SELECT trial_id, reached_goal, n_steps FROM trials ORDER BY trial_id").fetchall() == [
        (0, "kitchen", 4), (1, None, 3), (2, None, 5)]
    assert con.execute("SELECT trial_id, count(*) FROM trial_events GROUP BY ALL ORDER BY 1").fetchall() == [
        (0, 4), (1, 3), (2, 5)]
    assert con.execute("SELECT count(*) FROM context_signals").fetchone()[0] == 2 * (4 + 3 + 5)
    assert con.execute("SELECT u_lin FROM trial_events WHERE trial_id = 2 LIMIT 1").fetchone()[0] == pytest.approx(0.2)
    eventlog.write_trials(con, [])  # nothing to write: no transaction, no error
    assert con.execute("SELECT count(*) FROM trials").fetchone()[0] == 3


def test_a_batch_with_a_bad_trial_writes_none_of_it(tmp_path):
    con = _con(tmp_path)
    bad = _result(1, 3, None)
    bad.row["outcome"] = "lost"  # not an outcome word: the CHECK refuses it
    with pytest.raises(duckdb.Error):
        eventlog.write_trials(con, [(r.row, r.events, r.signals) for r in (_result(0, 4, None), bad)])
    for table in ("trials", "trial_events", "context_signals"):
        assert con.execute(f"SELECT count(*) FROM {table}").fetchone()[0] == 0


def test_run_trials_batches_and_writes_the_finished_ones_when_it_stops(tmp_path, monkeypatch):
    """Serial run_trials: trials finishing within WRITE_EVERY_S go in one transaction; when a
    trial fails, the finished trials still waiting are written before the error propagates."""
    con = _con(tmp_path)
    made = iter([_result(i, 3, None) for i in range(3)])

    def fake_run_trial(spec, ctx):
        if spec == "boom":
            raise RuntimeError("a trial failed")
        return next(made)

    writes = []
    real = eventlog.write_trials
    monkeypatch.setattr(X, "run_trial", fake_run_trial)
    monkeypatch.setattr(X.eventlog, "write_trials", lambda c, ts: (writes.append(len(ts)), real(c, ts)))
    monkeypatch.setattr(X, "WRITE_EVERY_S", 3600.0)  # nothing is due by time in this test
    with pytest.raises(RuntimeError, match="a trial failed"):
        X.run_trials(con, ["a", "b", "c", "boom"], None, tmp_path / "model.npz", workers=1, show=False)
    assert writes == [3]  # the three finished trials, together, before the error
    assert [r[0] for r in con.execute("SELECT trial_id FROM trials ORDER BY 1").fetchall()] == [0, 1, 2]

    made = iter([_result(10 + i, 2, None) for i in range(5)])
    writes.clear()
    monkeypatch.setattr(X, "WRITE_BATCH", 2)
    X.run_trials(con, ["a", "b", "c", "d", "e"], None, tmp_path / "model.npz", workers=1, show=False)
    assert writes == [2, 2, 1]  # at most WRITE_BATCH per transaction, the last one when the run ends
    assert con.execute("SELECT count(*) FROM trials").fetchone()[0] == 8
    assert np.array_equal(con.execute("SELECT DISTINCT trial_id FROM trial_events ORDER BY 1").df()["trial_id"],
                          [0, 1, 2, 10, 11, 12, 13, 14])
