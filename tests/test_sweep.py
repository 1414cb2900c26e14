"""``sweep``: grid files, executors, resume, the sweep view and the sweep report."""

from __future__ import annotations

import shutil
from pathlib import Path

import duckdb
import pytest

from psl_repro.errors import UsageError
from psl_repro.sweep.grid import load_grid, parse_grid, point_config
from psl_repro.sweep.run import run_sweep
from tests.conftest import ROOT, cli
from tests.world_helpers import compare_runs as _compare_runs

SWEEPS = ROOT / "docs" / "sweeps"
TINY = """profile = "quick"
max_steps = 100
point_reports = false
[grid]
seed = [0, 1]
epochs = [1]
"""


def quiet(*_):
    pass


@pytest.fixture(scope="module")
def tiny_grid(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("grid") / "tiny.toml"
    p.write_text(TINY)
    return p


@pytest.fixture(scope="module")
def pool_sweep(tiny_grid, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("pool") / "sweep"
    run_sweep(tiny_grid, out, executor="processes", workers=2, say=quiet)
    return out


@pytest.mark.slow
def test_dask_local_cluster_equals_the_process_pool(pool_sweep, tmp_path):
    pytest.importorskip("distributed")
    one = tmp_path / "one.toml"  # one of the pool's two points: a point is a point on either executor
    one.write_text(TINY.replace("seed = [0, 1]", "seed = [1]"))
    out = tmp_path / "dask"
    run_sweep(one, out, executor="dask", workers=2, say=quiet)
    for pid in ("epochs=1,seed=1",):
        a, b = pool_sweep / "points" / pid / "log.duckdb", out / "points" / pid / "log.duckdb"
        _compare_runs(a, b)
        ca, cb = duckdb.connect(str(a), read_only=True), duckdb.connect(str(b), read_only=True)
        q = "SELECT model_id, n_hypotheses, params_json FROM models"
        assert ca.execute(q).fetchall() == cb.execute(q).fetchall()
        ca.close()
        cb.close()


def test_sweep_view_counts_every_points_trials(pool_sweep):
    con = duckdb.connect(str(pool_sweep / "sweep.duckdb"), read_only=True)
    pts = con.execute("SELECT point_id, status, n_trials, log_path FROM sweep_points ORDER BY point_id").fetchall()
    assert [p[1] for p in pts] == ["finished", "finished"]
    per_point = {}
    for pid, _, n, rel in pts:
        c = duckdb.connect(str(pool_sweep / rel), read_only=True)
        per_point[pid] = c.execute("SELECT count(*) FROM trials").fetchone()[0]
        c.close()
        assert per_point[pid] == n == 18
    got = dict(con.execute("SELECT point_id, count(*) FROM sweep_trials GROUP BY ALL").fetchall())
    assert got == per_point
    seeds = dict(con.execute("SELECT seed, count(DISTINCT trial_id) FROM sweep_trials GROUP BY ALL").fetchall())
    assert seeds == {0: 18, 1: 18}
    con.close()
    md = (pool_sweep / "sweep.md").read_text()
    assert "Across seeds" in md and "epochs=1,seed=1" in md and "**psl**" in md
    # issue 30: the claims with the seed as the unit, a verdict column per seed and one from the seeds
    head = next(x for x in md.splitlines() if x.startswith("| claim | § | counted? |"))
    assert "| seed 0 | seed 1 | seed-level verdict |" in head and "Seed-level verdicts of the 13 counted claims" in md
    assert (pool_sweep / "figures" / "sweep_point_rates.png").stat().st_size > 0
    # each point's claims were judged in its worker and kept: the same as judging its log here
    from psl_repro.sweep.report import point_claims

    con = duckdb.connect(str(pool_sweep / "sweep.duckdb"), read_only=True)
    stored = dict(con.execute("SELECT point_id, claims_json FROM point_claims").fetchall())
    points = con.execute("SELECT * FROM sweep_points ORDER BY rowid").df()
    con.close()
    assert sorted(stored) == ["epochs=1,seed=0", "epochs=1,seed=1"]
    kept, again = point_claims(pool_sweep, points, stored), point_claims(pool_sweep, points)
    assert kept[0].equals(again[0]) and len(kept[0]) > 20
    assert "<img" in (pool_sweep / "sweep.html").read_text()


def test_resume_after_a_killed_sweep_does_not_duplicate_a_point(pool_sweep, tiny_grid, tmp_path):
    out = tmp_path / "killed"
    shutil.copytree(pool_sweep, out)
    # the state a kill during point seed=1 leaves: its row 'running', its log half-written and unfinished
    con = duckdb.connect(str(out / "sweep.duckdb"))
    con.execute("UPDATE sweep_points SET status = 'running', n_trials = NULL WHERE point_id = 'epochs=1,seed=1'")
    con.execute("DROP VIEW sweep_trials")
    con.execute("DROP TABLE point_trials")
    con.close()
    log = out / "points" / "epochs=1,seed=1" / "log.duckdb"
    c = duckdb.connect(str(log))
    for t in ("trial_events", "context_signals", "trials"):
        c.execute(f"DELETE FROM {t} WHERE trial_id >= 7")
    c.execute("DELETE FROM runs")
    c.close()
    done_log = out / "points" / "epochs=1,seed=0" / "log.duckdb"
    before = done_log.stat().st_mtime_ns
    with pytest.raises(UsageError, match="--resume"):
        run_sweep(tiny_grid, out, say=quiet)
    lines = []
    run_sweep(tiny_grid, out, workers=2, resume=True, say=lines.append)
    assert "1 finished already, 1 to run" in lines[0]
    assert done_log.stat().st_mtime_ns == before  # the finished point was not touched
    con = duckdb.connect(str(out / "sweep.duckdb"), read_only=True)
    assert con.execute("SELECT count(*), count(DISTINCT point_id) FROM sweep_points").fetchone() == (2, 2)
    assert con.execute("SELECT count(*) FROM sweep_trials").fetchone()[0] == 36
    assert con.execute("SELECT count(*) FROM (SELECT point_id, trial_id FROM sweep_trials GROUP BY ALL "
                       "HAVING count(*) > 1)").fetchone()[0] == 0
    con.close()
    _compare_runs(pool_sweep / "points" / "epochs=1,seed=1" / "log.duckdb", log)
    # a changed grid is refused on resume
    other = tmp_path / "other.toml"
    other.write_text(TINY.replace("[0, 1]", "[0, 2]"))
    with pytest.raises(UsageError, match="different grid"):
        run_sweep(other, out, resume=True, say=quiet)


def test_a_failed_point_is_recorded_and_the_sweep_goes_on(tiny_grid, tmp_path, monkeypatch):
    import psl_repro.sweep.run as sweep_run

    lines = []
    out = tmp_path / "failing"
    # a map that passes the check up front but is gone when the points run (docs/failure.md)
    gone = tmp_path / "gone.toml"
    gone.write_text((ROOT / "psl_repro" / "data" / "apartment.toml").read_text())
    real = sweep_run.point_config

    def config_then_remove(grid, point, map_path=None):
        cfg = real(grid, point, map_path)
        gone.unlink(missing_ok=True)
        return cfg

    monkeypatch.setattr(sweep_run, "point_config", config_then_remove)
    run_sweep(tiny_grid, out, workers=1, say=lines.append, map_path=str(gone))
    con = duckdb.connect(str(out / "sweep.duckdb"), read_only=True)
    rows = con.execute("SELECT status, error FROM sweep_points").fetchall()
    con.close()
    assert len(rows) == 2 and all(s == "failed" and "gone.toml" in e for s, e in rows)
    assert "did not finish" in (out / "sweep.md").read_text()


BAD_GRIDS = [
    ('profile = "quick"\n[grid]\nsed = [1]\n', "unknown key 'sed'"),
    ('profile = "quick"\n[grid]\nseed = [-1]\n', "grid seed"),
    ('profile = "quick"\n[grid]\nseed = 3\n', "grid seed: must be a non-empty list"),
    ('profile = "quick"\n[grid]\nseed = []\n', "grid seed: must be a non-empty list"),
    ('profile = "quick"\n[grid]\nseed = [1, 1]\n', "repeated value"),
    ('profile = "quick"\n[grid]\nconfidence = ["cubic"]\n', "grid confidence: unknown value 'cubic'"),
    ('profile = "quick"\n[grid]\nselection = ["best"]\n', "grid selection"),
    ('profile = "quick"\n[grid]\novert_history = ["laser"]\n', "grid overt_history"),
    ('profile = "quick"\n[grid]\nlearner = ["gpt"]\n', "grid learner"),
    ('profile = "quick"\n[grid]\nlaser_width = [0]\n', "grid laser_width"),
    ('profile = "quick"\n[grid]\nalpha_hat = [1.5]\n', "grid alpha_hat"),
    ('profile = "quick"\n[grid]\nlam_other = ["lots"]\n', "grid lam_other"),
    ('profile = "quick"\n[grid]\nepochs = [0]\n', "grid epochs"),
    ('profile = "quick"\n[grid]\nrepetitions = [1.5]\n', "grid repetitions"),
    ('profile = "huge"\n[grid]\nseed = [1]\n', "unknown profile 'huge'"),
    ('[grid]\nseed = [1]\n', "missing key 'profile'"),
    ('profile = "quick"\n', "needs a non-empty [grid]"),
    ('profile = "quick"\nworkers = 3\n[grid]\nseed = [1]\n', "unknown key 'workers'"),
    ('profile = "quick"\nmax_steps = 0\n[grid]\nseed = [1]\n', "max_steps"),
    ('profile = "quick"\n[grid\nseed = [1]\n', "not valid TOML"),
]


@pytest.mark.parametrize("text,message", BAD_GRIDS)
def test_bad_grid_files_give_their_error(tmp_path, text, message):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(UsageError, match=None) as exc:
        run_sweep(p, tmp_path / "out", say=quiet)
    assert message in str(exc.value) and "\n" not in str(exc.value)
    assert not (tmp_path / "out").exists()


def test_bad_grid_through_the_cli_is_one_line_exit_2(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('profile = "quick"\n[grid]\nsed = [1]\n')
    proc = cli("sweep", "--grid", str(p), "--out", str(tmp_path / "out"), check=False)
    assert proc.returncode == 2 and proc.stderr.strip().count("\n") == 0 and "'sed'" in proc.stderr
    missing = cli("sweep", "--grid", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o"), check=False)
    assert missing.returncode == 2 and "nope.toml" in missing.stderr
    assert not (tmp_path / "out").exists() and not (tmp_path / "o").exists()


def test_dask_missing_is_a_one_line_error(monkeypatch, tiny_grid, tmp_path):
    import builtins

    real = builtins.__import__

    def no_dask(name, *a, **k):
        if name.split(".")[0] in ("dask", "distributed"):
            raise ImportError(name)
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_dask)
    with pytest.raises(UsageError, match=r'pip install -e "\.\[dask\]"'):
        run_sweep(tiny_grid, tmp_path / "out", executor="dask", say=quiet)
    assert not (tmp_path / "out").exists()


EXPECTED = {  # shipped grid -> (profile, swept keys, number of points)
    "paper-10-seeds.toml": ("paper", {"seed"}, 10),
    "paper-10-seeds-text.toml": ("paper", {"overt_history", "train_skip", "train_order", "seed"}, 10),
    "ablation-as-run.toml": ("paper", {"train_order", "fallback", "seed"}, 12),
    "ablation-train-skip.toml": ("paper", {"train_skip", "seed"}, 6),
    "epsilon.toml": ("paper", {"laser_width", "seed"}, 15),
    "epsilon-one-seed.toml": ("paper", {"laser_width", "seed"}, 3),
    "ablation-confidence.toml": ("paper", {"confidence", "seed"}, 6),
    "ablation-selection.toml": ("paper", {"selection", "seed"}, 6),
    "ablation-overt-history.toml": ("paper", {"overt_history", "seed"}, 6),
    "ablation-fallback.toml": ("paper", {"fallback", "seed"}, 6),
    "ablation-first-event.toml": ("paper", {"overt_first_event", "seed"}, 6),
    "ablation-lam-other.toml": ("paper", {"lam_other", "seed"}, 9),
    "ablation-learner.toml": ("paper", {"learner", "seed"}, 6),
    "quick.toml": ("quick", {"seed"}, 2),
    "takeover-study.toml": ("paper", {"parent_choice", "selection", "lam_other", "seed"}, 24),
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_shipped_grids_parse(name):
    g = load_grid(SWEEPS / name)
    profile, keys, n = EXPECTED[name]
    pts = g.points()
    assert g.profile == profile and set(g.keys) == keys and len(pts) == n
    assert len({p.point_id for p in pts}) == n
    for p in pts:
        cfg = point_config(g, p)
        assert cfg.profile == profile
    if "seed" in keys and profile == "paper" and "one-seed" not in name:
        assert len(g.values["seed"]) >= 3


def test_point_config_carries_every_key():
    g = parse_grid({"profile": "quick", "max_steps": 50, "grid": {
        "seed": [4], "epochs": [3], "repetitions": [2], "lam_other": [0], "laser_width": [1.2], "alpha_hat": [0.8],
        "confidence": ["linear"], "selection": ["max"], "overt_history": ["sensors"], "learner": ["knn"],
        "fallback": ["straight"]}})
    (p,) = g.points()
    assert p.point_id == ("learner=knn,confidence=linear,selection=max,overt_history=sensors,fallback=straight,"
                          "lam_other=0,"
                          "laser_width=1.2,alpha_hat=0.8,epochs=3,repetitions=2,seed=4")
    from psl_repro.experiment import psl_params

    c = point_config(g, p)
    assert (c.seed, c.epochs, c.repetitions, c.learner) == (4, 3, 2, "knn")
    assert (c.settings.lam_other, c.settings.overt_history, c.settings.max_steps) == (0.0, "sensors", 50)
    assert c.settings.fallback == "straight"
    pp = psl_params(c.psl_overrides)
    assert (pp.alpha_hat, pp.confidence, pp.selection, pp.widths[2]) == (0.8, "linear", "max", 1.2)
    assert '"learner": "knn"' in c.to_json("m")
