"""What the speed work must not change (docs/performance.md): the logs stay identical, the
demonstration check beside training gives the check's own result, and the bench's profile
table adds up."""

from __future__ import annotations

import duckdb
import numpy as np

from psl_repro.eventlog import open_log
from psl_repro.eventlog.digest import log_digest, table_digest

#: the trial tables' columns when the digests below were taken; a new column does not move them
PINNED_COLUMNS = {
    "trials": ["trial_id", "run_id", "model_id", "condition", "start_area", "goal_area", "context", "mode",
               "repetition", "seed", "outcome", "reached_goal", "goal_time_s", "n_steps", "end_reason",
               "sensory_goal", "sensory_outcome", "sensory_time_s", "place_goal", "place_outcome", "place_time_s",
               "start_x", "start_y", "start_theta", "n_collisions", "fallback_steps"],
    "trial_events": ["trial_id", "step", "t", "u_lin", "u_ang", "laser", "x", "y", "theta", "n_matching",
                     "fallback", "collided", "hypothesis_id", "hypothesis_length", "source_demo_id", "source_step",
                     "place_x", "place_y"],
    "context_signals": ["trial_id", "step", "context", "lambda", "delta", "gamma"],
}
#: ``run-all --profile quick`` at seed 0 on the built-in apartment, logged by the code before the
#: speed work (commit 91bf742), re-pinned when the paper profile took the authors' parent choice
#: (docs/psl.md, row 14); every optimisation must leave these digests as they are
QUICK_SEED0 = {
    "trials": "1e15305340781c9e2ec606fae2a249b9398be8d553f2404be3d79d2254fbd2bc",
    "trial_events": "12b39f8e1d3b3eac1ceb9f42ff1b4be20dbfa6979481dbf1f7474a5d5fb8a078",
    "context_signals": "fcad6843f4ff9f3cb7ff37245fb552d6d8c47696297f28f4b07b11814f8ea06d",
}


def test_quick_run_logs_exactly_what_it_logged_before_the_speed_work(quick_log):
    con = open_log(quick_log, read_only=True)
    try:
        assert log_digest(con, PINNED_COLUMNS) == QUICK_SEED0
    finally:
        con.close()


def test_digest_command_prints_the_three_tables(quick_log):
    from tests.conftest import cli

    out = cli("digest", "--db", str(quick_log)).stdout.splitlines()
    assert [line.split()[0] for line in out] == ["trials", "trial_events", "context_signals"]
    assert all(len(line.split()[1]) == 64 for line in out)
    bad = cli("digest", "--db", "/nonexistent/log.duckdb", check=False)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_digest_sees_one_changed_bit_and_ignores_insertion_order_and_the_wall_clock():
    def log(rows):
        con = duckdb.connect(":memory:")
        con.execute("CREATE TABLE trials (trial_id INTEGER, x DOUBLE, wall_seconds DOUBLE)")
        con.executemany("INSERT INTO trials VALUES (?, ?, ?)", rows)
        return con

    a = table_digest(log([(1, 0.1, 5.0), (2, 0.2, 6.0)]), "trials")
    assert table_digest(log([(2, 0.2, 1.0), (1, 0.1, 9.0)]), "trials") == a
    assert table_digest(log([(1, np.nextafter(0.1, 1.0), 5.0), (2, 0.2, 6.0)]), "trials") != a
    assert table_digest(log([(1, 0.1, 5.0)]), "trials") != a


def test_the_check_beside_training_gives_the_checks_own_result(default_plan, default_demos):
    from psl_repro import experiment as X
    from psl_repro import verification as V
    from psl_repro.config import RunConfig
    from psl_repro.trials.runner import TrialSettings

    short = TrialSettings(max_steps=40)  # the check's runs end at the step limit: cheap, and still compared
    config = RunConfig(profile="quick", epochs=1, verify_runs=1, settings=short)
    profile = config.resolved_profile()
    con = open_log(":memory:")
    pending = X.start_verification(con, "r", default_plan, default_demos, profile, config, workers=2)
    assert pending is not None
    pool, fut = pending
    try:
        beside, _secs = fut.result()
    finally:
        pool.shutdown()
    alone = V.verify_demonstrations(default_plan, default_demos, 1, 0, 1, config.settings,
                                    params=X.psl_params(config.psl_overrides))
    assert [(v.behavior, v.runs, v.correct, v.fallback_share, v.collisions) for v in beside] == \
           [(v.behavior, v.runs, v.correct, v.fallback_share, v.collisions) for v in alone]
    # one worker, --strict-verify (the check must stop the run before training) or no check: in order
    assert X.start_verification(con, "r", default_plan, default_demos, profile, config, workers=1) is None
    strict = RunConfig(profile="quick", epochs=1, verify_runs=1, strict_verify=True)
    assert X.start_verification(con, "r", default_plan, default_demos, profile, strict, workers=2) is None
    none = RunConfig(profile="quick", epochs=1, verify_runs=0)
    assert X.start_verification(con, "r", default_plan, default_demos, none.resolved_profile(), none, 2) is None


def test_profile_parts_subtract_what_runs_inside_them():
    from psl_repro.benches.trial import step_parts

    def key(path, name):
        return (f"/x/psl_repro/{path}", 1, name)

    # cumulative seconds: World.step 5 (the scan inside it 2), predict_with_contexts 4 (context part 1)
    stats = {key("world/laser.py", "scan"): (1, 1, 0.0, 2.0, {}),
             key("world/robot.py", "step"): (1, 1, 0.0, 5.0, {}),
             key("psl/library.py", "predict_with_contexts"): (1, 1, 0.0, 4.0, {}),
             key("psl/library.py", "_context_predictions"): (1, 1, 0.0, 1.0, {}),
             key("psl/other.py", "step"): (1, 1, 0.0, 100.0, {})}  # same name, another file: not counted
    parts = dict(step_parts(stats, total=12.0))
    assert parts["laser cast"] == 2.0 and parts["pymunk step and speed controller"] == 3.0
    assert parts["PSL prediction for control"] == 3.0 and parts["per-context predictions (eq. 14)"] == 1.0
    assert parts["the runner's loop and the rest"] == 12.0 - 9.0


def test_cprofile_is_a_flag_of_the_trial_bench_only():
    from tests.conftest import cli

    bad = cli("bench", "psl", "--cprofile", check=False)
    assert bad.returncode == 2 and bad.stderr.strip() == \
        "error: --cprofile: only bench trial has a profile, not 'psl'" and "bench:" not in bad.stdout
    old = cli("bench", "trial", "--profile", check=False)  # --profile names a run profile (run-all)
    assert old.returncode == 2 and "renamed --cprofile" in old.stderr and "bench:" not in old.stdout
