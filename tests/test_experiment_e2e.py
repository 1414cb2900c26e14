"""End to end through the real CLI and real DuckDB files: run-all, determinism, resume, bad input."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import duckdb
import numpy as np
import pandas as pd
import pytest

from tests.conftest import ROOT, cli, copy_run
from tests.world_helpers import compare_runs as _compare_runs, connect, same_column, table

SPEC_COLUMNS = {  # the log's required tables and columns
    "runs": "run_id started_at finished_at profile seed config_json code_version",
    "demos": "demo_id behavior seed n_steps duration_s verified",
    "demo_events": "demo_id step t x y theta u_lin u_ang laser",
    "models": "model_id run_id n_hypotheses epochs train_seconds params_json",
    "training_epochs": "model_id epoch n_hypotheses correct_fraction seconds",
    "trials": "trial_id run_id model_id condition start_area goal_area context mode repetition seed outcome "
              "reached_goal goal_time_s n_steps end_reason wall_seconds sensory_outcome sensory_time_s place_goal "
              "place_outcome place_time_s",
    "trial_events": "trial_id step t u_lin u_ang laser x y theta n_matching fallback source_demo_id source_step "
                    "place_x place_y",
    "context_signals": "trial_id step context lambda delta gamma",
}
def test_quick_run_log_has_every_table_and_valid_trials(quick_log):
    con = connect(quick_log)
    for name, cols in SPEC_COLUMNS.items():
        have = {r[0] for r in con.execute(f"SELECT column_name FROM information_schema.columns WHERE table_name = '{name}'").fetchall()}
        assert set(cols.split()) <= have, (name, set(cols.split()) - have)
    types = dict(con.execute("SELECT column_name, data_type FROM information_schema.columns "
                             "WHERE table_name = 'trial_events'").fetchall())
    assert types["laser"] == "FLOAT[20]"
    trials = table(con, "SELECT * FROM trials ORDER BY trial_id")
    assert len(trials) == 18 and list(trials.trial_id) == list(range(18))
    assert set(trials.outcome) <= {"correct", "wrong_goal", "failed"}
    assert set(trials[trials["mode"] == "overt"].end_reason) <= {"goal", "step_limit"}
    assert set(trials[trials["mode"] == "covert"].end_reason) <= {"rest", "step_limit", "no_prediction"}
    for judged, time in (("outcome", "goal_time_s"), ("place_outcome", "place_time_s"), ("sensory_outcome", "sensory_time_s")):
        assert set(trials[judged]) <= {"correct", "wrong_goal", "failed"}
        assert (trials[time].isna() == (trials[judged] == "failed")).all()
    assert (trials.reached_goal.isna() == (trials.outcome == "failed")).all()
    assert sorted(trials.groupby("mode").size().tolist()) == [9, 9]
    ev = table(con, "SELECT trial_id, count(*) n, min(step) lo, max(step) hi, max(abs(t - 0.05 * step)) dt "
                    "FROM trial_events GROUP BY trial_id ORDER BY trial_id")
    assert list(ev.trial_id) == list(range(18))
    assert (ev.lo == 0).all() and (ev.hi == ev.n - 1).all() and (ev.dt < 1e-9).all()
    assert (ev.n.values == trials.n_steps.values).all()
    sig = table(con, "SELECT trial_id, count(*) n FROM context_signals GROUP BY trial_id ORDER BY trial_id")
    assert (sig.n.values == 3 * trials.n_steps.values).all()
    assert con.execute("SELECT count(*) FROM runs").fetchall()[0][0] == 1
    assert con.execute("SELECT count(*) FROM demos WHERE verified").fetchall()[0][0] == 12
    m = table(con, "SELECT * FROM models")
    assert len(m) == 1 and m.epochs[0] == 2
    assert len(table(con, "SELECT * FROM training_epochs")) == 2
    con.close()


def test_the_log_names_the_code_that_wrote_it(quick_log):
    """runs.code_version is the version with the commit (psl_repro/provenance.py, tests/test_code_version.py)."""
    from psl_repro import __version__
    from psl_repro.provenance import code_version

    con = duckdb.connect(str(quick_log), read_only=True)
    try:
        (logged,) = con.execute("SELECT code_version FROM runs").fetchone()
    finally:
        con.close()
    assert logged == code_version() and logged.startswith(__version__)


def test_workers_one_and_two_give_identical_logs(quick_run, prepared, tmp_path):
    out = copy_run(prepared(profile="quick"), tmp_path / "serial")
    cli("run-all", "--profile", "quick", "--workers", "1", "--no-report", "--out", str(out))
    _compare_runs(quick_run / "log.duckdb", out / "log.duckdb")
    assert not (out / "report.md").exists()  # --no-report: the log only


@pytest.mark.parametrize("mode", ["overt", "covert"])
def test_single_trial_rerun_with_its_seed_is_identical(quick_log, tmp_path, mode):
    con = connect(quick_log)
    tid, cond, seed = con.execute(f"SELECT trial_id, condition, seed FROM trials WHERE mode = '{mode}' "
                                  "ORDER BY n_steps DESC LIMIT 1").fetchall()[0]
    con.close()
    out = tmp_path / mode / "log.duckdb"  # trial --out DIR writes DIR/log.duckdb
    # by its id (the explorer's rerun command) overtly, by its seed covertly: either reruns it exactly
    which = ["--trial-id", str(tid)] if mode == "overt" else ["--condition", cond, "--mode", mode, "--seed", str(seed)]
    proc = cli("trial", "--db", str(quick_log), *which, "--out", str(out.parent))
    assert cond in proc.stdout and mode in proc.stdout
    ca, cb = connect(quick_log), connect(out)
    assert cb.execute("SELECT trial_id FROM trials").fetchall() == [(tid if mode == "overt" else 0,)]
    for name, key in (("trial_events", "step"), ("context_signals", "step, context")):
        a = ca.execute(f"SELECT * FROM {name} WHERE trial_id = {tid} ORDER BY {key}").df()
        b = cb.execute(f"SELECT * FROM {name} ORDER BY {key}").df()
        assert len(a) == len(b) > 0
        for c in a.columns if mode == "overt" else a.columns.drop("trial_id"):  # by seed: written as trial 0
            same_column(a[c], b[c], c)
    ra = ca.execute(f"SELECT outcome, reached_goal, goal_time_s, n_steps, end_reason FROM trials WHERE trial_id = {tid}").fetchall()
    rb = cb.execute("SELECT outcome, reached_goal, goal_time_s, n_steps, end_reason FROM trials").fetchall()
    assert ra == rb
    ca.close()
    cb.close()


@pytest.mark.slow
def test_resume_after_sigkill_completes_without_duplicates(quick_run, prepared, tmp_path):
    out = copy_run(prepared(profile="quick"), tmp_path / "killed")
    env = {**os.environ, "PSL_REPRO_NO_PROGRESS": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "psl_repro", "run-all", "--profile", "quick", "--workers", "1",
                             "-v", "--out", str(out)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, env=env)
    seen = []
    for line in proc.stdout:  # waits on the run's own output, not on a clock
        seen.append(line)
        if line.startswith("trial 6/18"):
            proc.send_signal(signal.SIGKILL)
            break
    proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL, "".join(seen)
    con = connect(out / "log.duckdb")
    before = con.execute("SELECT count(*) FROM trials").fetchall()[0][0]
    assert 6 <= before < 18
    assert con.execute("SELECT count(*) FROM runs").fetchall()[0][0] == 0  # not finished
    con.close()
    # without --resume the unfinished run is refused
    refused = cli("run-all", "--profile", "quick", "--out", str(out), check=False)
    assert refused.returncode == 2 and "--resume" in refused.stderr
    done = cli("run-all", "--profile", "quick", "--workers", "2", "--resume", "--no-report", "--out", str(out))
    assert f"{before} of 18 already in the log" in done.stdout
    con = connect(out / "log.duckdb")
    ids = [r[0] for r in con.execute("SELECT trial_id FROM trials ORDER BY trial_id").fetchall()]
    assert ids == list(range(18))
    dup = con.execute("SELECT count(*) FROM (SELECT trial_id, step, count(*) c FROM trial_events "
                      "GROUP BY ALL HAVING c > 1)").fetchall()[0][0]
    assert dup == 0
    assert con.execute("SELECT count(*) FROM models").fetchall()[0][0] == 1
    assert con.execute("SELECT count(*) FROM demos").fetchall()[0][0] == 12
    con.close()
    # and the interrupted-then-resumed run equals the uninterrupted one
    _compare_runs(quick_run / "log.duckdb", out / "log.duckdb")


# ---------------------------------------------------------------- bad input (exit 2, one line)
def _bad(*args, must_not_exist=None):
    proc = cli(*args, check=False)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = [l for l in proc.stderr.splitlines() if l.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    assert "Traceback" not in proc.stderr
    if must_not_exist is not None:
        assert not must_not_exist.exists()
    return lines[0]


def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, quick_run):
    out = tmp_path / "never"
    assert "unknown profile 'fast'" in _bad("run-all", "--profile", "fast", "--out", str(out), must_not_exist=out)
    assert "--workers" in _bad("run-all", "--workers", "0", "--out", str(out), must_not_exist=out)
    assert "--workers" in _bad("run-all", "--workers", "-3", "--out", str(out), must_not_exist=out)
    assert "missing.toml" in _bad("run-all", "--map", str(tmp_path / "missing.toml"), "--out", str(out), must_not_exist=out)
    bad_map = tmp_path / "bad.toml"
    bad_map.write_text((ROOT / "psl_repro/data/apartment.toml").read_text().replace('start = "bed"', 'start = "bedd"'))
    assert "bedd" in _bad("run-all", "--map", str(bad_map), "--out", str(out), must_not_exist=out)
    # a finished run is not run again without --resume, and nothing is added to it
    con = connect(quick_run / "log.duckdb")
    n = con.execute("SELECT count(*) FROM run_phases").fetchall()[0][0]
    con.close()
    assert "already holds a finished run" in _bad("run-all", "--profile", "quick", "--out", str(quick_run))
    con = connect(quick_run / "log.duckdb")
    assert con.execute("SELECT count(*) FROM run_phases").fetchall()[0][0] == n
    con.close()
    # a log from another schema version
    other = tmp_path / "other"
    other.mkdir()
    c = duckdb.connect(str(other / "log.duckdb"))
    c.execute("CREATE TABLE meta (key VARCHAR, value VARCHAR)")
    c.execute("INSERT INTO meta VALUES ('schema_version', '999')")
    c.close()
    assert "schema version" in _bad("run-all", "--resume", "--out", str(other))
    assert "schema version" in _bad("query", "--db", str(other / "log.duckdb"), "SELECT 1")
    # unknown condition, unreadable log, bad SQL
    log = str(quick_run / "log.duckdb")
    assert "unknown condition 'bedd-kitchen'" in _bad("trial", "--db", log, "--condition", "bedd-kitchen",
                                                       "--mode", "overt", "--seed", "1")
    assert "no such log" in _bad("query", "--db", str(tmp_path / "nope.duckdb"), "SELECT 1")
    assert "query:" in _bad("query", "--db", log, "SELECT * FROM no_such_table")
    assert "--seed" in _bad("run-all", "--seed", "-1", "--out", str(out), must_not_exist=out)


def test_query_prints_table_and_csv(quick_log):
    proc = cli("query", "--db", str(quick_log), "SELECT mode, count(*) AS n FROM trials GROUP BY mode ORDER BY mode")
    assert "covert" in proc.stdout and "overt" in proc.stdout
    csv = cli("query", "--db", str(quick_log), "--csv", "SELECT mode, count(*) AS n FROM trials GROUP BY mode ORDER BY mode")
    assert csv.stdout.splitlines() == ["mode,n", "covert,9", "overt,9"]


def test_train_command_writes_a_model_and_its_epochs(quick_log, tmp_path):
    import shutil

    db = tmp_path / "log.duckdb"
    shutil.copy(quick_log, db)
    out = tmp_path / "m.npz"
    proc = cli("train", "--db", str(db), "--model-file", str(out), "--epochs", "1")
    assert out.is_file() and "hypotheses" in proc.stdout
    con = connect(db)
    assert con.execute("SELECT count(*) FROM models").fetchall()[0][0] == 2
    assert con.execute("SELECT max(epoch) FROM training_epochs WHERE model_id IN "
                       "(SELECT model_id FROM models WHERE run_id IS NULL)").fetchall()[0][0] == 1
    con.close()
    assert "exists" in _bad("train", "--db", str(db), "--model-file", str(out))
    # --out is a folder (DIR/model.npz); the old meaning, a model file, is refused with the new option's name
    assert "--model-file" in _bad("train", "--db", str(db), "--out", str(tmp_path / "again.npz"))
    proc = cli("train", "--db", str(db), "--out", str(tmp_path / "knn"), "--learner", "knn")
    assert (tmp_path / "knn" / "model.npz").is_file() and "-> " in proc.stdout
    con = connect(db)
    params = con.execute("SELECT params_json FROM models ORDER BY rowid DESC LIMIT 1").fetchone()[0]
    con.close()
    assert '"k"' in params
