"""λ modes of trials (docs/recognition.md): goal (the paper's), all, recognition (λ_t = γ_t, eq. 15)."""

from __future__ import annotations

import hashlib
import json
import shutil

import duckdb
import numpy as np
import pytest

from tests.conftest import cli
from psl_repro.trials.conditions import PROFILES, trial_list
from psl_repro.trials.goals import outcome

#: sha256 of the quick run's rows, written by the code before λ modes existed (issue 21), re-pinned
#: when the paper profile took the authors' parent choice (docs/psl.md, row 14): the default mode
#: must leave them as they were (wall_seconds and the new lambda_mode left out).
GOLDEN = {
    "trials": "fa56c91db9f14cdf2054fc4b84a9c0b684cdc954dfbb60d18d49cac35bbbb6be",
    "trial_events": "8c2377295026f2f5ed724bf29960b50ad5eaac9cb03e997571fa1c7aa34db39c",
    "context_signals": "6257c02c22b143826052ee460228ab5a72f8254e1542b57790476933a42d27fd",
}


def digests(db) -> dict[str, str]:
    con = duckdb.connect(str(db), read_only=True)
    try:
        out = {}
        for table, order, drop in (("trials", "trial_id", {"wall_seconds", "lambda_mode"}),
                                   ("trial_events", "trial_id, step", set()),
                                   ("context_signals", "trial_id, step, context", set())):
            cols = [r[0] for r in con.execute(f"DESCRIBE {table}").fetchall() if r[0] not in drop]
            h = hashlib.sha256()
            for row in con.execute(f"SELECT {', '.join(repr(c).replace(chr(39), chr(34)) for c in cols)} "
                                   f"FROM {table} ORDER BY {order}").fetchall():
                h.update(repr(row).encode())
            out[table] = h.hexdigest()
        return out
    finally:
        con.close()


def prepared_as(prepared, tmp_path, lambda_mode: str, **settings):
    """A copy of the quick profile's pre-trial folder (demonstrations and model) relabelled with
    another λ mode: the model does not depend on trial settings, so run-all takes it over."""
    from psl_repro.config import RunConfig
    from psl_repro.trials.runner import TrialSettings
    from psl_repro.world.floorplan import load_map

    out = tmp_path / "run"
    shutil.copytree(prepared(profile="quick"), out)
    config = RunConfig(profile="quick", settings=TrialSettings(lambda_mode=lambda_mode, **settings))
    con = duckdb.connect(str(out / "log.duckdb"))
    con.execute("UPDATE meta SET value = ? WHERE key = 'config_json'", [config.to_json(load_map().map_id)])
    con.close()
    return out


def test_the_default_goal_mode_leaves_the_quick_run_as_it_was(quick_log):
    assert digests(quick_log) == GOLDEN
    con = duckdb.connect(str(quick_log), read_only=True)
    assert con.execute("SELECT DISTINCT lambda_mode FROM trials").fetchall() == [("goal",)]
    con.close()


def test_goalless_conditions_are_the_starts_with_paired_seeds(default_plan):
    p = PROFILES["quick"]
    goal = trial_list(default_plan, p, 0)
    for mode in ("all", "recognition"):
        specs = trial_list(default_plan, p, 0, mode)
        assert len(specs) == len(default_plan.start_areas) * p.repetitions * 2
        assert all(s.condition.goal_area is None and s.condition.context is None for s in specs)
        assert [s.condition.name for s in specs[:3]] == list(default_plan.start_areas)
    assert [s.seed for s in trial_list(default_plan, p, 0, "all")] == [s.seed for s in trial_list(default_plan, p, 0, "recognition")]
    assert len(goal) == 18 and goal[0].condition.goal_area is not None


def test_outcome_without_a_goal_is_reached_or_failed():
    assert outcome(None, "kitchen") == "reached"
    assert outcome(None, None) == "failed"
    assert outcome("kitchen", "kitchen") == "correct" and outcome("kitchen", "tv") == "wrong_goal"


def test_unknown_lambda_mode_is_one_line_and_writes_nothing(tmp_path):
    out = tmp_path / "run"
    r = cli("run-all", "--profile", "quick", "--lambda", "sometimes", "--out", out, check=False)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--lambda" in r.stderr
    assert not out.exists()


@pytest.fixture(scope="module")
def goalless_runs(prepared, tmp_path_factory):
    """run-all --lambda all and --lambda recognition on the quick profile (200 steps a trial)."""
    out = {}
    for mode in ("all", "recognition"):
        folder = prepared_as(prepared, tmp_path_factory.mktemp(mode), mode, max_steps=200)
        cli("run-all", "--profile", "quick", "--lambda", mode, "--max-steps", "200", "--workers", "1", "--out", folder)
        out[mode] = folder / "log.duckdb"
    return out


def test_goalless_runs_log_the_mode_and_the_lambda_used(goalless_runs):
    for mode, db in goalless_runs.items():
        con = duckdb.connect(str(db), read_only=True)
        rows = con.execute("SELECT condition, goal_area, context, lambda_mode, outcome, reached_goal FROM trials").fetchall()
        assert len(rows) == 6 and {r[3] for r in rows} == {mode}
        assert all(r[1] is None and r[2] is None for r in rows)
        assert all((r[4] == "failed") == (r[5] is None) and r[4] in ("reached", "failed") for r in rows)
        lam = con.execute('SELECT step, "lambda", gamma FROM context_signals ORDER BY trial_id, step, context').fetchnumpy()
        con.close()
        at0 = lam["step"] == 0
        assert np.all(lam["lambda"][at0] == 1.0)  # all active at first (setAllActive)
        if mode == "all":
            assert np.all(lam["lambda"] == 1.0)
        else:  # λ_t = γ_t after the first step (propagateToLibrary)
            np.testing.assert_array_equal(lam["lambda"][~at0], lam["gamma"][~at0])
            assert np.ptp(lam["lambda"][~at0]) > 0.5


def test_trial_reruns_a_goalless_trial(goalless_runs):
    con = duckdb.connect(str(goalless_runs["recognition"]), read_only=True)
    cond, mode, seed, steps, reached = con.execute(
        "SELECT condition, mode, seed, n_steps, reached_goal FROM trials WHERE trial_id = 0").fetchone()
    con.close()
    r = cli("trial", "--db", goalless_runs["recognition"], "--condition", cond, "--mode", mode, "--seed", seed)
    assert f"{steps} steps" in r.stdout and r.stdout.startswith(f"{cond} {mode}")
    bad = cli("trial", "--db", goalless_runs["recognition"], "--condition", "bed-kitchen", "--mode", mode,
              "--seed", seed, check=False)
    assert bad.returncode == 2 and "--lambda recognition" in bad.stderr


def test_a_goalless_report_shows_where_the_robot_goes(goalless_runs):
    md = (goalless_runs["recognition"].parent / "report.md").read_text(encoding="utf-8")
    assert "## λ mode recognition: where the robot goes from each start" in md
    assert "| recognition | bed | overt | path | 1 |" in md and "How fast γ settles" in md
    assert "Claims of Sections 7" not in md and "fig07_goal_rates" not in md
    assert "Does the start pick its own behaviour's goal?" in md and "| overt | bed | ToTV | tv | 1 |" in md
    assert (goalless_runs["all"].parent / "figures" / "fig04_environment.png").is_file()


def test_the_sweep_grid_takes_lambda_mode():
    from psl_repro.errors import UsageError
    from psl_repro.sweep.grid import parse_grid

    g = parse_grid({"profile": "quick", "grid": {"lambda_mode": ["goal", "all", "recognition"]}})
    assert g.values["lambda_mode"] == ["goal", "all", "recognition"]
    with pytest.raises(UsageError, match="lambda_mode"):
        parse_grid({"profile": "quick", "grid": {"lambda_mode": ["sometimes"]}})
