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
from tests.test_hostile import (GRID, _corrupted, corrupt_log, inline_sweep, no_progress, one_line,  # noqa: F401
                                sweep_rows)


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

    def served(*a, **k):
        raise AssertionError("explore started serving a bad log")

    monkeypatch.setattr(server, "make_server", served)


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
    one = tmp_path / "one.duckdb"  # what trial --out writes: a trial and nothing else
    assert main(["trial", "--db", str(quick_log), "--condition", "bed-tv", "--mode", "overt", "--seed", "1",
                 "--max-steps", "20", "--out", str(one)]) == 0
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
    ["train", "--db", "{log}", "--out", "{d}/" + LONG + ".npz"],
    ["explore", "--db", "{d}/" + LONG],
    ["query", "--db", "{d}/" + LONG + "/log.duckdb", "SELECT 1"],
    ["replay", "--db", "{log}", "--trial", "1", "--out", "{d}/" + LONG + ".gif"],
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
    ["train", "--db", "{log}", "--out", ""], ["query", "--db", "", "SELECT 1"], ["sweep", "--grid", "", "--out", "s"],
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
