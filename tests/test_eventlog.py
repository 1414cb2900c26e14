"""The log records its control step, checks its outcome words and refuses a row without a
column (issue 32, item 4); a log from before ``meta`` held the step is still read."""

from __future__ import annotations

import duckdb
import numpy as np
import pytest

from analysis import install_views
from psl_repro import eventlog
from psl_repro.outcomes import STEP_SECONDS, Outcome


def _trial_row(**changes) -> dict:
    row = {c: [None] for c in eventlog.columns("trials")}
    row.update(trial_id=[1], run_id=["r"], mode=["overt"], condition=["bed-kitchen"], n_steps=[40],
               outcome=[Outcome.CORRECT])
    row.update({k: [v] for k, v in changes.items()})
    return row


@pytest.fixture
def log(tmp_path):
    con = eventlog.open_log(tmp_path / "log.duckdb")
    yield con
    con.close()


def test_columns_are_the_tables_columns(log):
    for table in eventlog.TABLES:
        got = [r[0] for r in log.execute("SELECT column_name FROM information_schema.columns WHERE table_name = ? "
                                         "ORDER BY ordinal_position", [table]).fetchall()]
        assert list(eventlog.columns(table)) == got, table


def test_meta_records_the_step_and_a_fresh_log_still_holds_nothing(tmp_path, log):
    assert log.execute("SELECT value FROM meta WHERE key = 'step_seconds'").fetchall() == [(repr(STEP_SECONDS),)]
    assert eventlog.step_seconds(log) == STEP_SECONDS
    log.close()
    assert eventlog.holds_nothing(tmp_path / "log.duckdb")


def test_the_step_is_read_from_meta_not_assumed(log):
    """A log that says another step gives that step to the readers (the SQL view included)."""
    log.execute("UPDATE meta SET value = '0.1' WHERE key = 'step_seconds'")
    with eventlog.transaction(log):
        eventlog.append(log, "trials", _trial_row())
    assert eventlog.step_seconds(log) == 0.1
    install_views(log)
    assert log.execute("SELECT duration_s FROM trial_outcomes").fetchall() == [(pytest.approx(4.0),)]


def test_a_log_from_before_meta_held_the_step(log):
    log.execute("DELETE FROM meta WHERE key = 'step_seconds'")
    with eventlog.transaction(log):
        eventlog.append(log, "trials", _trial_row())
    assert eventlog.step_seconds(log) == STEP_SECONDS
    install_views(log)
    assert log.execute("SELECT duration_s FROM trial_outcomes").fetchall() == [(pytest.approx(40 * STEP_SECONDS),)]


@pytest.mark.parametrize("column", ["outcome", "sensory_outcome", "place_outcome"])
def test_the_schema_refuses_a_word_that_is_no_outcome(log, column):
    with pytest.raises(duckdb.ConstraintException):
        with eventlog.transaction(log):
            eventlog.append(log, "trials", _trial_row(**{column: "success"}))
    for i, o in enumerate(Outcome):  # every word of Outcome goes in
        with eventlog.transaction(log):
            eventlog.append(log, "trials", _trial_row(trial_id=10 + i, **{column: o}))
    assert log.execute("SELECT count(*) FROM trials").fetchall()[0][0] == len(Outcome)


def test_append_refuses_a_row_without_a_column(log):
    row = _trial_row()
    del row["place_outcome"], row["n_steps"]
    with pytest.raises(ValueError) as e:
        with eventlog.transaction(log):
            eventlog.append(log, "trials", row)
    assert str(e.value) == "append to trials: missing column(s) n_steps, place_outcome"
    assert log.execute("SELECT count(*) FROM trials").fetchall()[0][0] == 0


def test_append_refuses_an_unknown_column(log):
    with pytest.raises(ValueError, match=r"^append to training_epochs: unknown column\(s\) loss$"):
        eventlog.append(log, "training_epochs", {"model_id": ["m"], "epoch": [1], "n_hypotheses": [3],
                                                 "correct_fraction": [0.5], "seconds": [0.1], "loss": [1.0]})


def test_append_takes_every_column_given_as_null(log):
    """A column given as None, NaN or masked is NULL by choice, not by omission."""
    eventlog.append(log, "training_epochs", {"model_id": ["m"], "epoch": np.array([1]), "n_hypotheses": [None],
                                             "correct_fraction": np.array([np.nan]),
                                             "seconds": np.ma.masked_array([0.0], mask=[True])})
    assert log.execute("SELECT * FROM training_epochs").fetchall() == [("m", 1, None, None, None)]
