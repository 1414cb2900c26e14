"""recognize (docs/recognition.md): the metrics by hand, bad input, and one run through the CLI."""

from __future__ import annotations

import math
import shutil

import duckdb
import numpy as np
import pytest

from psl_repro.recognition import (StreamMetrics, Summary, best_sigma, confusion, gamma_track, stream_metrics,
                                   summarize, time_to_recognition, winners)
from tests.conftest import cli

ABC = ("A", "B", "C")


def test_winners_name_no_one_on_a_tie():
    g = np.array([[1 / 3] * 3, [0.5, 0.3, 0.2], [0.4, 0.4, 0.2], [0.1, 0.8, 0.1]])
    assert winners(g).tolist() == [-1, 0, -1, 1]


@pytest.mark.parametrize("right, k", [([False, True, True], 1), ([True, True], 0), ([True, False], None), ([], None),
                                      ([False, True, False, True], 3), ([False, False], None)])
def test_time_to_recognition_is_the_first_step_after_which_it_stays_right(right, k):
    assert time_to_recognition(right) == k


def test_stream_metrics_by_hand():
    g = np.array([[1 / 3] * 3, [0.5, 0.3, 0.2], [0.2, 0.5, 0.3], [0.1, 0.8, 0.1]])
    m = stream_metrics(g, ABC, "B")  # winners: tie, A, B, B
    assert m == StreamMetrics(n_steps=4, final_guess="B", final_correct=True, fraction_right=0.5,
                              recognition_step=2, recognition_fraction=0.5)
    wrong = stream_metrics(g, ABC, "A")
    assert (wrong.final_guess, wrong.final_correct, wrong.fraction_right, wrong.recognition_step) == ("B", False, 0.25, None)
    with pytest.raises(ValueError, match="truth"):
        stream_metrics(g, ABC, "D")


def test_confusion_rows_are_the_truth_and_the_last_column_a_tie():
    c = confusion(["A", "A", "B", "C"], ["A", "B", "B", None], ABC)
    assert c.tolist() == [[1, 1, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]]


def test_summary_counts_a_stream_never_recognised_as_the_whole_stream():
    ms = [StreamMetrics(10, "A", True, 0.9, 1, 0.1), StreamMetrics(10, "A", True, 0.8, 3, 0.3),
          StreamMetrics(10, "B", False, 0.0, None, None)]
    s = summarize(ms)
    assert s == Summary(n=3, n_final_correct=2, final_accuracy=2 / 3, mean_fraction_right=pytest.approx(1.7 / 3),
                        median_recognition_fraction=0.3, n_recognised=2)
    assert summarize(ms[2:]).median_recognition_fraction == 1.0


def test_gamma_track_is_eq_15_from_uniform():
    d = np.array([[np.nan, np.nan], [0.0, 1.0], [0.0, 0.0]])
    g = gamma_track(d, ("A", "B"), sigma=1.0)
    a = 1 / (1 + math.exp(-0.5))
    np.testing.assert_allclose(g, [[0.5, 0.5], [a, 1 - a], [a, 1 - a]])


def test_best_sigma_prefers_accuracy_then_early_recognition_then_small():
    s = {0.1: Summary(12, 11, 11 / 12, 0.9, 0.3, 12), 0.2: Summary(12, 12, 1.0, 0.9, 0.4, 12),
         0.4: Summary(12, 12, 1.0, 0.9, 0.2, 12), 0.8: Summary(12, 12, 1.0, 0.9, 0.2, 12)}
    assert best_sigma(s) == 0.4


# ------------------------------------------------------------------ the command
@pytest.fixture()
def log_copy(quick_log, tmp_path):
    return shutil.copy(quick_log, tmp_path / "log.duckdb")


def _count(db, table):
    con = duckdb.connect(str(db), read_only=True)
    try:
        return con.execute(f"SELECT count(*) FROM {table}").fetchone()[0]
    finally:
        con.close()


@pytest.mark.parametrize("args, words", [(["--sigma", "0"], "--sigma"), (["--sigma", "0.1", "-2"], "--sigma"),
                                         (["--holdout", "k-fold"], "--holdout"), (["--learner", "svm"], "--learner")])
def test_bad_options_are_one_line_and_write_nothing(log_copy, args, words):
    before = open(log_copy, "rb").read()
    r = cli("recognize", "--db", log_copy, *args, check=False)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and words in r.stderr
    assert open(log_copy, "rb").read() == before


def test_a_log_without_demonstrations_is_refused(tmp_path):
    from psl_repro import eventlog

    db = tmp_path / "empty.duckdb"
    eventlog.open_log(db).close()
    before = db.read_bytes()
    r = cli("recognize", "--db", db, check=False)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "no demonstrations" in r.stderr
    assert db.read_bytes() == before
    r = cli("recognize", "--db", tmp_path / "missing.duckdb", check=False)
    assert r.returncode == 2 and not (tmp_path / "missing.duckdb").exists()


@pytest.mark.slow
def test_recognize_end_to_end_with_knn(log_copy):
    """The real command on a real quick-profile log: held-out demonstrations, novel overt trials and
    the drives along the default apartment's novel routes (tests/test_novel_routes.py)."""
    r = cli("recognize", "--db", log_copy, "--learner", "knn", "--sigma", "0.05", "0.1", "0.2")
    assert "12 held-out demonstrations (knn, k = 1)" in r.stdout and "6 overt runs of novel conditions" in r.stdout
    assert "6 drives along novel routes" in r.stdout
    con = duckdb.connect(str(log_copy), read_only=True)
    try:
        (rid, learner, best, n_hold, n_novel), = con.execute(
            "SELECT recognition_id, learner, best_sigma, n_holdout, n_novel FROM recognitions").fetchall()
        assert (learner, n_hold, n_novel) == ("knn", 12, 12) and best in (0.05, 0.1, 0.2)
        kinds = dict(con.execute("SELECT kind, count(*) FROM recognition_streams GROUP BY kind").fetchall())
        assert kinds == {"holdout": 36, "novel_overt": 18, "novel_teleop": 18}
        # every held-out stream is as long as its demonstration and its signals have every step x context
        bad = con.execute("""SELECT count(*) FROM recognition_streams s JOIN demos d USING (demo_id)
                             WHERE s.kind = 'holdout' AND s.n_steps <> d.n_steps""").fetchone()[0]
        assert bad == 0
        n = con.execute("SELECT sum(n_steps) * 3 FROM recognition_streams WHERE kind = 'holdout'").fetchone()[0]
        assert _count(log_copy, "recognition_signals") == n
        # the stored metrics are those of the stored γ
        from psl_repro.recognition import stream_metrics as sm

        sid, truth, frac, step = con.execute("SELECT stream_id, truth, fraction_right, recognition_step FROM "
                                             "recognition_streams WHERE kind = 'holdout' AND sigma = 0.1 "
                                             "ORDER BY stream_id LIMIT 1").fetchone()
        g = con.execute("SELECT gamma FROM recognition_signals WHERE stream_id = ? AND sigma = 0.1 "
                        "ORDER BY step, context", [sid]).fetchnumpy()["gamma"].reshape(-1, 3)
        ctx = [c for (c,) in con.execute("SELECT DISTINCT context FROM recognition_signals ORDER BY 1").fetchall()]
        m = sm(g, ctx, truth)
        assert (m.fraction_right, m.recognition_step) == (pytest.approx(frac), step)
    finally:
        con.close()


def test_the_report_shows_the_recognition_results(log_copy, tmp_path):
    """After recognize, the report's recognition section and Figures 12-13 read its tables."""
    import importlib
    from types import SimpleNamespace

    from analysis import data
    from psl_repro import report

    cli("recognize", "--db", log_copy, "--learner", "knn", "--sigma", "0.1", "0.2", "--no-novel")
    con = duckdb.connect(str(log_copy), read_only=True)
    try:
        r = SimpleNamespace(trials=data.trials(con))
        inputs = report.gather(con, r, ratings=False)
        assert not inputs.goalless and len(inputs.recognition[0]) == 1
        assert report.figure_names(con)[-2:] == report.RECOGNITION_FIGURES
        inputs.figures = {n: (importlib.import_module(f"paper_figures.{n}").draw(con, tmp_path), "")
                          for n in report.RECOGNITION_FIGURES}
        inputs.plan = data.plan_from_log(con)
        md = report.build(inputs, sections=[report.sections.section_recognition,
                                            report.sections.section_some_figures]).markdown(tmp_path)
    finally:
        con.close()
    assert "## Recognising a behaviour while it is shown" in md and "| knn | 0.2 | 12 |" in md
    assert "Confusion at σ" in md and "fig12_recognition_gamma.png" in md and "fig13_recognition_sigma.png" in md


def test_right_at_reads_the_winner_at_each_share_of_the_stream():
    from psl_repro.recognition import right_at

    ctx = ("A", "B")
    g = np.array([[0.5, 0.5]] * 2 + [[0.2, 0.8]] * 3 + [[0.9, 0.1]] * 15)  # 20 steps: tie, B, then A
    assert right_at(g, ctx, "A", (0.1, 0.25, 0.5)) == {0.1: False, 0.25: True, 0.5: True}  # steps 2, 5, 10
    assert right_at(g, ctx, "B", (0.1, 0.2)) == {0.1: True, 0.2: True}
    assert right_at(g[:2], ctx, "A", (0.5,)) == {0.5: False}  # a tie names no one
    assert right_at(np.zeros((0, 2)), ctx, "A", (0.1,)) == {0.1: False}


def test_nested_sigma_is_chosen_on_the_inner_streams():
    """The inner streams alone choose σ: a wide σ recognises them at once here, a narrow one late."""
    from psl_repro.recognition import nested_sigma

    ctx = ("A", "B")
    # δ: the true context's error 0.1 below the other's at every step
    d = np.column_stack([np.full(40, 0.3), np.full(40, 0.4)])
    d[0] = np.nan
    s = nested_sigma([d, d], ["A", "A"], ctx, (0.01, 0.5))
    # both recognise at the end; the earliest median recognition decides
    from psl_repro.recognition import gamma_track, stream_metrics

    early = {x: stream_metrics(gamma_track(d, ctx, x), ctx, "A").recognition_fraction for x in (0.01, 0.5)}
    assert s == min(early, key=lambda x: (early[x], x))
    # inner streams whose truth is B under the same δ: never recognised at either σ; the smallest σ on ties
    assert nested_sigma([d, d], ["B", "B"], ctx, (0.5, 0.01)) == 0.01
