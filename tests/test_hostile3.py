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
