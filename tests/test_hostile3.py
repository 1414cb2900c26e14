"""The holes of issue 33 (hostile round 3), one test per class (docs/failure.md): logs that
are truncated, corrupt or of another kind, odd path names, unbounded grids, interrupted
writes and input checks. The explorer's Host check is in tests/test_explore.py and
tests/test_explore_browser.py.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import duckdb
import pytest

from psl_repro import eventlog
from psl_repro.cli import main
# fixtures too: corrupt_log, inline_sweep, and no_progress (autouse: no progress lines unless a test asks)
from tests.test_hostile import GRID, corrupt_log, inline_sweep, no_progress, one_line  # noqa: F401


def snapshot(folder: Path) -> dict:
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# ---------------------------------------------------------------- 2. one checked path for every reader
@pytest.fixture(scope="module")
def damaged(quick_log, tmp_path_factory) -> dict[str, Path]:
    """Logs that are not whole: half the quick log's bytes, a text file, a DuckDB file of
    another kind, and a log of another schema version, each in its own folder."""
    d = tmp_path_factory.mktemp("damaged")
    out = {}
    for name in ("truncated", "text", "other", "version"):
        (d / name).mkdir()
        out[name] = d / name / "log.duckdb"
    data = quick_log.read_bytes()
    out["truncated"].write_bytes(data[: len(data) // 2])
    out["text"].write_bytes(b"a text file, not a log\n" * 300)
    con = duckdb.connect(str(out["other"]))
    con.execute("CREATE TABLE people (name VARCHAR)")
    con.close()
    con = eventlog.open_log(out["version"])
    con.execute("UPDATE meta SET value = '1' WHERE key = 'schema_version'")
    con.close()
    return out


READERS = {
    "train": ["train", "--db", "{log}", "--epochs", "1"],
    "trial": ["trial", "--db", "{log}", "--condition", "bed-tv", "--mode", "overt", "--seed", "1"],
    "recognize": ["recognize", "--db", "{log}", "--no-novel", "--epochs", "1", "--workers", "1"],
    "explore": ["explore", "--db", "{log}", "--port", "0"],
    "query": ["query", "--db", "{log}", "SELECT 1"],
    "simulate": ["simulate", "--db", "{log}", "--goal", "ToKitchen", "--steps", "5"],
    "digest": ["digest", "--db", "{log}"],
    "analyze": ["analyze", "--db", "{log}"],
}
WORDS = {"truncated": "truncated log", "text": "not a DuckDB file", "other": "not a psl_repro log",
         "version": "not a psl_repro log", "corrupt": "corrupt log"}


@pytest.fixture()
def never_serve(monkeypatch):
    """explore must refuse before it serves: a server started here is a failure, not a hang."""
    import psl_repro.explore.server as server
    import psl_repro.explore.workbench as workbench  # imported first, so that its own name stays the real one

    def served(*a, **k):
        raise AssertionError("explore started serving a bad log")

    monkeypatch.setattr(server, "make_server", served)
    monkeypatch.setattr(workbench, "make_server", served)


@pytest.mark.parametrize("kind", ["truncated", "text", "other", "version"])
@pytest.mark.parametrize("command", list(READERS))
def test_every_reader_refuses_a_log_that_is_not_whole(capsys, damaged, kind, command, never_serve):
    log = damaged[kind]
    before = snapshot(log.parent)
    line = one_line(capsys, [a.format(log=log) for a in READERS[command]])
    assert str(log) in line and WORDS[kind] in line, line
    assert snapshot(log.parent) == before  # nothing written: no model.npz, no recognition


@pytest.mark.parametrize("command", ["train", "trial", "recognize", "explore", "query", "simulate"])
def test_every_reader_refuses_a_corrupt_log(capsys, corrupt_log, command, never_serve, tmp_path):
    log = shutil.copy(corrupt_log, tmp_path / "log.duckdb")
    line = one_line(capsys, [a.format(log=log) for a in READERS[command]])
    assert str(log) in line and "corrupt log" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.duckdb"]


@pytest.fixture(scope="module")
def demos_only(quick_log, tmp_path_factory) -> Path:
    """What demonstrate leaves: the quick log without its trials (and without a model)."""
    log = tmp_path_factory.mktemp("demos") / "log.duckdb"
    shutil.copy(quick_log, log)
    con = duckdb.connect(str(log))
    for t in ("trials", "trial_events", "context_signals", "models", "training_epochs"):
        con.execute(f"DELETE FROM {t}")
    con.close()
    return log


@pytest.mark.parametrize("command", ["explore", "analyze"])
def test_a_log_without_trials_is_refused_where_trials_are_needed(capsys, demos_only, command, never_serve):
    line = one_line(capsys, [a.format(log=demos_only) for a in READERS[command]])
    assert str(demos_only) in line and "holds no trials" in line and command in line


def test_trial_on_a_log_without_demonstrations_says_so(capsys, quick_log, tmp_path):
    one = tmp_path / "one" / "log.duckdb"  # what trial --out DIR writes: a trial and nothing else
    assert main(["trial", "--db", str(quick_log), "--condition", "bed-tv", "--mode", "overt", "--seed", "1",
                 "--max-steps", "20", "--out", str(one.parent)]) == 0
    capsys.readouterr()
    line = one_line(capsys, ["trial", "--db", one, "--condition", "bed-tv", "--mode", "overt", "--seed", "1"])
    assert str(one) in line and "holds no demonstrations" in line and "trial" in line


# ---------------------------------------------------------------- 7. query on a sweep database
def test_query_reads_a_sweep_database(capsys, inline_sweep, tmp_path):
    out = tmp_path / "s"
    inline_sweep("seed = [0, 1]\n", out)
    assert main(["query", "--db", str(out / "sweep.duckdb"), "--csv",
                 "SELECT seed, count(*) AS n FROM sweep_trials GROUP BY ALL ORDER BY seed"]) == 0
    assert capsys.readouterr().out.splitlines() == ["seed,n", "0,3", "1,3"]
    # still read-only and shut off from other files
    line = one_line(capsys, ["query", "--db", out / "sweep.duckdb", f"COPY sweep_points TO '{tmp_path}/x.csv'"])
    assert "query:" in line and not (tmp_path / "x.csv").exists()


# ---------------------------------------------------------------- 3. path names
LONG = "n" * 300


@pytest.mark.parametrize("argv", [
    ["run-all", "--profile", "quick", "--out", "{d}/" + LONG],
    ["import-demos", "{d}/" + LONG + ".csv", "--out", "{d}/o"],
    ["import-demos", "{d}/demos.csv", "--out", "{d}/" + LONG + "/o"],
    ["train", "--db", "{log}", "--model-file", "{d}/" + LONG + ".npz"],
    ["explore", "--db", "{d}/" + LONG],
    ["query", "--db", "{d}/" + LONG + "/log.duckdb", "SELECT 1"],
    ["replay", "--db", "{log}", "--trial", "1", "--gif", "{d}/" + LONG + ".gif"],
    ["sweep", "--grid", "{d}/" + LONG, "--out", "{d}/s"],
])
def test_a_name_longer_than_the_system_allows_is_one_line(capsys, tmp_path, quick_log, argv, never_serve):
    line = one_line(capsys, [a.format(d=tmp_path, log=quick_log) for a in argv])
    assert "a name of 30" in line and "bytes in this path" in line, line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv", [
    ["demonstrate", "--no-verify", "--out", "{link}"],
    ["figures", "--db", "{log}", "--out", "{link}"],
    ["sweep", "--grid", "{grid}", "--out", "{link}"],
    ["run-all", "--profile", "quick", "--out", "{link}"],
])
def test_a_dangling_symlink_as_out_is_one_line(capsys, tmp_path, quick_log, argv):
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "gone" / "dir")
    grid = tmp_path / "g.toml"
    grid.write_text(GRID + "seed = [0]\n")
    line = one_line(capsys, [a.format(link=link, log=quick_log, grid=grid) for a in argv])
    assert str(link) in line and "does not exist" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.toml", "link"]


@pytest.mark.parametrize("argv", [
    ["run-all", "--profile", "quick", "--out", ""], ["demonstrate", "--out", ""], ["figures", "--db", "{log}", "--out", ""],
    ["train", "--db", "{log}", "--model-file", ""], ["query", "--db", "", "SELECT 1"], ["sweep", "--grid", "", "--out", "s"],
    ["import-demos", "", "--out", "o"],
])
def test_an_empty_path_is_refused(capsys, tmp_path, quick_log, argv, monkeypatch):
    monkeypatch.chdir(tmp_path)
    line = one_line(capsys, [a.format(log=quick_log) for a in argv])
    assert "'' is an empty path" in line
    assert list(tmp_path.iterdir()) == []


def test_a_point_id_longer_than_a_folder_name_is_refused(capsys, tmp_path, monkeypatch):
    import psl_repro.paths as paths

    monkeypatch.setattr(paths, "name_max", lambda path: 40)  # as on a file system of short names
    grid = tmp_path / "g.toml"
    grid.write_text(GRID + "lam_other = [0.123456789012345]\nlaser_width = [1.23456789012345]\n")
    line = one_line(capsys, ["sweep", "--grid", grid, "--out", tmp_path / "s"])
    assert "point id lam_other=0.123456789012345" in line and "longer than a folder name" in line
    assert not (tmp_path / "s").exists()


# ---------------------------------------------------------------- 4. sweeps with bounds
def test_a_grid_too_large_is_refused_without_expanding_it(capsys, tmp_path):
    import time

    from psl_repro.sweep.grid import MAX_POINTS

    grid = tmp_path / "g.toml"
    grid.write_text(GRID + "".join(f"{k} = [{', '.join(map(str, range(1, 101)))}]\n"
                                   for k in ("seed", "epochs", "repetitions", "train_skip", "verify_runs")))
    t0 = time.monotonic()
    line = one_line(capsys, ["sweep", "--grid", grid, "--out", tmp_path / "s"])
    assert time.monotonic() - t0 < 20  # counted, never expanded (10^10 points)
    assert "10,000,000,000 points" in line and f"at most {MAX_POINTS:,}" in line
    assert not (tmp_path / "s").exists()


def test_a_grid_at_the_bound_is_planned_with_progress(inline_sweep, tmp_path, monkeypatch, capsys):
    import psl_repro.progress as progress
    from psl_repro.sweep import grid as G

    monkeypatch.delenv("PSL_REPRO_NO_PROGRESS", raising=False)
    monkeypatch.setattr(progress, "EVERY_S", 0.0)
    monkeypatch.setattr(G, "MAX_POINTS", 6)
    out = tmp_path / "s"
    inline_sweep("seed = [0, 1, 2]\nlam_other = [0.0, 0.5]\n", out)
    assert "planning points: 6/6 (100 %)" in capsys.readouterr().err
    with pytest.raises(Exception, match="= 8 points; a sweep runs at most 6"):
        inline_sweep("seed = [0, 1, 2, 3]\nlam_other = [0.0, 0.5]\n", tmp_path / "s2")


# ---------------------------------------------------------------- 6. input checks
def test_a_binary_grid_or_scan_is_one_line(capsys, tmp_path, quick_log):
    grid = tmp_path / "g.toml"
    grid.write_bytes(b"\xff\xfe\x00profile\x80 = 1\n")
    line = one_line(capsys, ["sweep", "--grid", grid, "--out", tmp_path / "s"])
    assert str(grid) in line and "not UTF-8" in line
    scan = tmp_path / "scan.txt"
    scan.write_bytes(b"\xff\xfe\x00\x80")
    line = one_line(capsys, ["simulate", "--db", quick_log, "--goal", "ToTV", "--start-scan", scan])
    assert str(scan) in line and "not UTF-8" in line


# ---------------------------------------------------------------- 5. interrupted or full disks
def _half_then_full(path, data: bytes):
    import errno

    with open(path, "wb") as fh:
        fh.write(data[: len(data) // 2])
    raise OSError(errno.ENOSPC, "No space left on device")


def _no_partial(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if ".partial-" in p.name or p.name.endswith(".tmp")]


def test_disk_full_while_writing_a_gif_leaves_none(capsys, quick_log, tmp_path, monkeypatch):
    from PIL import Image

    monkeypatch.setattr(Image.Image, "save", lambda self, fp, *a, **k: _half_then_full(fp, b"GIF89a" * 1000))
    line = one_line(capsys, ["replay", "--db", quick_log, "--trial", "1", "--frames", "2", "--gif", tmp_path / "t.gif"])
    assert "disk full" in line
    assert list(tmp_path.iterdir()) == []


def test_disk_full_while_writing_a_simulation_leaves_none(capsys, quick_log, tmp_path, monkeypatch):
    import pandas as pd

    monkeypatch.setattr(pd.DataFrame, "to_csv", lambda self, path, *a, **k: _half_then_full(path, b"step,u\n" * 999))
    line = one_line(capsys, ["simulate", "--db", quick_log, "--goal", "ToTV", "--steps", "5", "--out", tmp_path])
    assert "disk full" in line
    assert list(tmp_path.iterdir()) == []


def test_disk_full_while_saving_a_model_leaves_no_file_and_no_row(capsys, quick_log, tmp_path, monkeypatch):
    import errno
    import zipfile

    log = shutil.copy(quick_log, tmp_path / "log.duckdb")

    def full(self, *a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(zipfile.ZipFile, "writestr", full)
    con = duckdb.connect(str(log), read_only=True)
    models = con.execute("SELECT count(*) FROM models").fetchall()
    con.close()
    line = one_line(capsys, ["train", "--db", log, "--epochs", "1", "--model-file", tmp_path / "m.npz"])
    assert "disk full" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.duckdb"]
    con = duckdb.connect(str(log), read_only=True)
    assert con.execute("SELECT count(*) FROM models").fetchall() == models
    con.close()


def test_disk_full_in_query_export_is_the_disk_full_line(capsys, quick_log, tmp_path, monkeypatch):
    """DuckDB's own words for it ("Async write failed ... No space left on device"), simulated."""
    import psl_repro.cli as cli

    real = cli.query_connection

    class Full:
        def __init__(self, con):
            self.con = con

        def execute(self, sql, *a):
            raise duckdb.IOException('IO Error: Async write failed for range [offset=148, size=4345117]: '
                                     '{"exception_type":"IO","exception_message":"Could not write file \\"x.csv\\": '
                                     'No space left on device","errno":"28"}')

        def sql(self, sql):
            return self.execute(sql)

        def close(self):
            self.con.close()

    monkeypatch.setattr(cli, "query_connection", lambda db, d=None: Full(real(db, d)))
    line = one_line(capsys, ["query", "--db", quick_log, "--export-dir", tmp_path, "COPY trials TO 'x.csv'"])
    assert line == "error: disk full (No space left on device): free some space, then run the same command again"


def test_disk_full_in_a_real_query_export(capsys, quick_log, tmp_path):
    from tests.test_hostile import _tmpfs

    disk = _tmpfs(tmp_path / "disk", "64k")
    try:
        line = one_line(capsys, ["query", "--db", quick_log, "--export-dir", disk, "COPY trial_events TO 'x.csv'"])
        assert line.startswith("error: disk full (No space left on device)")
    finally:
        import subprocess

        subprocess.run(["umount", "-l", str(disk)], capture_output=True)


@pytest.mark.parametrize("leftover", ["empty file", "tables only", "schema stamped"])
def test_a_run_that_never_wrote_its_schema_is_taken_over(tmp_path, leftover):
    from psl_repro.experiment import check_out

    out = tmp_path / "run"
    out.mkdir()
    log = out / "log.duckdb"
    if leftover == "empty file":  # a sweep point or run-all that met a full disk at its first write
        log.write_bytes(b"")
    elif leftover == "tables only":
        con = duckdb.connect(str(log))
        con.execute(f"CREATE TABLE meta ({eventlog.TABLES['meta']})")
        con.close()
    else:
        eventlog.open_log(log).close()
    assert check_out(out, True, "{}") == "new" and check_out(out, False, "{}") == "new"
    assert not log.exists()


def test_a_log_with_a_row_is_not_taken_over_as_empty(tmp_path, quick_log):
    assert not eventlog.holds_nothing(quick_log)
    other = tmp_path / "other.duckdb"
    con = duckdb.connect(str(other))
    con.execute("CREATE TABLE people (name VARCHAR)")
    con.close()
    assert not eventlog.holds_nothing(other)  # not ours: left alone (and refused by name)
    (tmp_path / "x.duckdb").write_bytes(b"text" * 100)
    assert not eventlog.holds_nothing(tmp_path / "x.duckdb")


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
@pytest.mark.parametrize("command,sig,code,word", [("sweep", "SIGINT", 130, "interrupted"),
                                                   ("recognize", "SIGTERM", 143, "terminated")])
@pytest.mark.slow
def test_a_signal_during_pool_work_is_one_line_without_a_leak_warning(quick_log, tmp_path, command, sig, code, word):
    """The workers' tqdm bars made a named semaphore that a terminated worker leaked: the
    resource tracker's "leaked semaphore" warning came after the one line (issue 33)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from tests.conftest import ROOT, default_signals
    from tests.test_failure import _cmdline, _descendants

    if command == "sweep":
        args = ["sweep", "--grid", str(ROOT / "docs" / "sweeps" / "quick.toml"), "--workers", "2",
                "--out", str(tmp_path / "s")]
    else:
        args = ["recognize", "--db", str(shutil.copy(quick_log, tmp_path / "log.duckdb")), "--no-novel",
                "--workers", "2"]
    proc = subprocess.Popen([sys.executable, "-m", "psl_repro", *args], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "PSL_REPRO_NO_PROGRESS": "1"},
                            preexec_fn=default_signals)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # until the workers are at work (their bars made)
            assert proc.poll() is None, proc.stderr.read()
            if command == "sweep" and any("model: " in f.read_text() for f in (tmp_path / "s").glob("points/*/run.txt")):
                break  # a point has trained (its bars made)
            workers = [p for p in _descendants(proc.pid) if b"spawn_main" in _cmdline(p)]
            if command == "recognize" and len(workers) >= 2 and all(
                    int(Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()[11]) > 150 for p in workers):
                break  # each worker has used 1.5 s of CPU: imported, and training
            time.sleep(0.1)
        proc.send_signal(getattr(signal, sig))
        err = proc.communicate(timeout=300)[1]  # every writer of stderr gone: the resource tracker too
        assert proc.returncode == code and err.strip() == word, err
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.fixture(scope="module")
def demo_frame(default_demos):
    import pandas as pd

    from psl_repro.demos.importer import export_demos

    d = Path(__import__("tempfile").mkdtemp())
    return pd.read_csv(export_demos(default_demos[:2], d / "demos.csv"))


@pytest.mark.parametrize("edit,message", [
    (lambda df: df.assign(laser_3=df["laser_3"].astype(str)), "column 'laser_3': holds text values, not numbers"),
    (lambda df: df.assign(u_lin=df["u_lin"].astype(str)), "column 'u_lin': holds text values"),
    (lambda df: df.assign(context=""), "column 'context' is an empty string"),
    (lambda df: df.assign(context="  "), "column 'context' is an empty string"),
])
def test_parquet_values_of_the_wrong_kind_are_refused(capsys, demo_frame, tmp_path, edit, message):
    f = tmp_path / "demos.parquet"
    edit(demo_frame.copy()).to_parquet(f, index=False)
    line = one_line(capsys, ["import-demos", f, "--out", tmp_path / "o"])
    assert str(f) in line and message in line, line
    assert not (tmp_path / "o").exists()


def test_parquet_with_numbers_and_null_context_imports(capsys, demo_frame, tmp_path):
    f = tmp_path / "demos.parquet"
    demo_frame.assign(context=None, x=None).to_parquet(f, index=False)
    assert main(["import-demos", str(f), "--out", str(tmp_path / "o")]) == 0
    assert "imported 2 demonstrations" in capsys.readouterr().out


def test_bench_explore_without_a_log_is_exit_2(capsys, tmp_path, monkeypatch):
    import psl_repro.benches as benches

    monkeypatch.setattr(benches, "calibrate", lambda: 1.0)
    monkeypatch.setenv("PSL_REPRO_BENCH_LOG", str(tmp_path / "none.duckdb"))
    rc = main(["bench", "explore"])
    err = capsys.readouterr().err
    assert rc == 2 and "none.duckdb" in err and len(err.strip().splitlines()) == 1, err


# ---------------------------------------------------------------- papercuts
def test_the_first_compile_says_so_and_the_cache_is_used_after(tmp_path):
    """numba's on-disk cache (cache=True): a cold cache compiles with a line on stderr saying
    so and how long it took; the next process loads the cache and says nothing."""
    pytest.importorskip("numba")
    import os
    import subprocess
    import sys

    from tests.conftest import ROOT

    code = ("import numpy as np; from psl_repro.psl import _compiled; "
            "print(_compiled.load('numba').history_problem(np.zeros((3, 22))))")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    env.pop("PSL_REPRO_KERNELS", None)
    runs = [subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
            for _ in range(2)]
    assert [r.stdout.strip() for r in runs] == ["0", "0"], [r.stderr for r in runs]
    first = runs[0].stderr.splitlines()
    assert first[0].startswith("kernels: compiling the numba kernels (once; later runs load them from numba's cache)")
    assert first[-1].startswith("kernels: compiled 1 numba kernel(s) in ") and first[-1].endswith(" s")
    assert runs[1].stderr == ""
    assert list((tmp_path / "cache").rglob("*history_problem*.nbi"))


def test_the_two_trainings_have_their_own_progress_labels(capsys, monkeypatch, default_plan, default_demos):
    import psl_repro.progress as progress
    import psl_repro.verification as V
    from psl_repro.learners import train_model

    monkeypatch.delenv("PSL_REPRO_NO_PROGRESS", raising=False)
    monkeypatch.setattr(progress, "EVERY_S", 0.0)
    train_model(default_demos[:3], 1, 0)
    assert "model training epochs: 1/1 (100 %)" in capsys.readouterr().err
    labels = []

    def record(demos, epochs, seed, params=None, show=False, label="model training"):
        labels.append(label)
        raise RuntimeError("stop here")

    monkeypatch.setattr(V, "train_model", record)
    with pytest.raises(RuntimeError):
        V.verify_behavior(default_plan, default_plan.behaviors[0], default_demos, 1, 0, runs=1)
    assert labels == [f"demonstration check ({default_plan.behaviors[0].name}) training"]


def test_figure_11s_link_pairs_the_covert_run_with_an_overt_run_that_reached_the_goal():
    import pandas as pd

    from psl_repro.report import overt_partner

    t = pd.DataFrame({"trial_id": [1, 2, 3, 4, 5], "mode": ["covert", "overt", "overt", "overt", "overt"],
                      "condition": ["bed-elevator"] * 4 + ["bed-tv"], "repetition": [2, 2, 0, 5, 2],
                      "outcome": ["failed", "wrong_goal", "correct", "correct", "correct"]})
    assert int(overt_partner(t, t.iloc[0])["trial_id"]) == 3  # rep 2 went elsewhere; rep 0 is nearer than 5
    t.loc[1, "outcome"] = "correct"
    assert int(overt_partner(t, t.iloc[0])["trial_id"]) == 2  # its own repetition's, when it reached the goal
    t.loc[[1, 2, 3], "outcome"] = "failed"
    assert int(overt_partner(t, t.iloc[0])["trial_id"]) == 2  # none reached it: the same repetition's
    assert overt_partner(t[t["condition"] == "bed-tv"], t.iloc[0]) is None


@pytest.mark.parametrize("name", ["fig10_storage_room", "fig11_bed_elevator"])
def test_figures_10_and_11_have_legible_text_that_crosses_no_curve(name, quick_log, tmp_path, monkeypatch):
    """Shown at the report's width (1200 px), 7-pt text was too small to read; and Figure 10's
    "covert exit" label lay over the overt curve."""
    import importlib

    import numpy as np

    from paper_figures import style

    figs = []
    real = style.save
    monkeypatch.setattr(style, "save", lambda fig, path: figs.append(fig) or real(fig, path))
    importlib.import_module(f"paper_figures.{name}").draw(quick_log, tmp_path)
    fig = figs[0]
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    renderer = fig.canvas.get_renderer()
    charts = [ax for ax in fig.axes if ax.get_aspect() != 1.0 and ax.get_label() != "<colorbar>"]  # not the maps
    assert charts
    for ax in charts:
        texts = [ax.title, ax.xaxis.label, ax.yaxis.label, *ax.texts, *ax.get_xticklabels(), *ax.get_yticklabels()]
        if ax.get_legend():
            texts += ax.get_legend().get_texts()
        small = [(t.get_text(), t.get_fontsize()) for t in texts if t.get_text() and t.get_fontsize() < 9]
        assert not small, small
        boxes = [t.get_window_extent(renderer) for t in ax.texts if t.get_text().strip()]
        if ax.get_legend():
            boxes.append(ax.get_legend().get_window_extent(renderer))
        for line in ax.get_lines():
            xy = line.get_transform().transform(np.column_stack(line.get_data()).astype(float))
            xy = xy[np.isfinite(xy).all(axis=1)]
            for b in boxes:
                inside = (xy[:, 0] > b.x0) & (xy[:, 0] < b.x1) & (xy[:, 1] > b.y0) & (xy[:, 1] < b.y1)
                if line.get_linestyle() != "None" and len(xy) > 2:  # a curve, not a marker or a rule
                    assert not inside.any(), (ax.get_title(), line.get_label())
