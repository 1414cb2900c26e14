"""The report of a quick run, the analyze/figures/replay commands, and their bad-input cases."""

import duckdb
import pytest
from PIL import Image

from analysis import paper
from tests.conftest import cli


def test_report_holds_paper_and_our_numbers(quick_run):
    md = (quick_run / "report.md").read_text(encoding="utf-8")
    html = (quick_run / "report.html").read_text(encoding="utf-8")
    for mode in ("overt", "covert"):
        for o, v in paper.GOAL_RATES[mode].items():
            assert f"| {mode} | {o} |" in md and f"| {100 * v:.0f} % |" in md
    con = duckdb.connect(str(quick_run / "log.duckdb"), read_only=True)
    ours = dict(con.execute("SELECT mode, round(100 * avg(CASE WHEN outcome = 'correct' THEN 1 ELSE 0 END)) "
                            "FROM trials GROUP BY mode").fetchall())
    con.close()
    for mode, v in ours.items():
        assert any(line.startswith(f"| {mode} | correct |") and f"| {v:.0f} %" in line for line in md.splitlines())
    assert "Student" in md and "Welch" in md and "Student p" in md
    assert f"p < {paper.TIME_TEST_P_BELOW}" in md
    assert "Classifier agreement" in md and "Differences from the paper" in md
    assert "**H1**" in md and "**H2**" in md and "This run:" in md
    lines = md.splitlines()
    assert any("verdicts are one seed's" in x and "paper-10-seeds.toml" in x for x in lines[:10])  # issue 30
    k = lines.index("**Summary.**")
    bullets = []
    for x in lines[k + 2:]:
        if not x.startswith("- "):
            break
        bullets.append(x)
    assert k <= 5 and bullets[0].startswith("- Counted claims of Sections 5, 7, 7.1 and 8")
    assert any("no independent check" in b for b in bullets)  # issue 17, item 10
    assert any(b.startswith("- Storage-room prolongation") for b in bullets)
    # issue 30 item 4: the covert headline shows the paper's instrument and the coherent judgement beside the place
    cov = next(i for i, x in enumerate(lines) if x.startswith("- Covert goal reaching"))
    assert cov < 10 and "dead-reckoned path" in lines[cov] and "imagined place" in lines[cov]
    assert "coherent reenactment" in lines[cov]
    assert not any("part ways after a median 0.0 s" in b or "does not show as the paper's" in b for b in bullets)
    assert any(b.startswith("- Bed → elevator abbreviation") for b in bullets)
    assert "reactive fallback" not in md  # the logged fallback is named instead (item 11)
    assert "imagined place" in md and "sensory classifier" in md and "dead-reckoned path" in md
    assert "trial_wall" not in md and "0.0e+00" not in md and "analysis: 0.0 s" not in md
    run_time = next(x for x in lines if x.startswith("Run time:"))
    labels = [part.split(":")[0] for part in run_time[len("Run time: "):].split("; ")]
    assert len(labels) == len(set(labels))
    assert html.count("data:image/png;base64,") == 11  # Figures 4-11, the lost-match, take-over and coherence diagnostics
    assert "<table>" in html and "Welch" in html


def test_analyze_prints_key_tables(quick_log):
    out = cli("analyze", "--db", str(quick_log)).stdout
    assert "goal-reach rates" in out and "Welch p" in out and "classifier agreement" in out


@pytest.mark.slow
def test_figures_command_and_replay(quick_log, tmp_path):
    proc = cli("figures", "--db", str(quick_log), "--out", str(tmp_path / "f"))
    assert len(list((tmp_path / "f").glob("fig*.png"))) == 8, proc.stdout
    con = duckdb.connect(str(quick_log), read_only=True)
    tid = con.execute("SELECT trial_id FROM trials WHERE mode = 'covert' ORDER BY n_steps DESC, trial_id LIMIT 1").fetchall()[0][0]
    con.close()
    gif = tmp_path / "t.gif"
    cli("replay", "--db", str(quick_log), "--trial", str(tid), "--gif", str(gif), "--frames", "12")
    im = Image.open(gif)
    assert im.n_frames >= 5


@pytest.mark.parametrize("case", ["missing", "unknown_trial", "not_a_log", "empty_duckdb"])
def test_bad_input_exits_2_and_writes_nothing(case, quick_log, tmp_path):
    db = {"missing": tmp_path / "nope.duckdb", "unknown_trial": quick_log}.get(case)
    if case == "not_a_log":
        db = tmp_path / "junk.duckdb"
        db.write_text("not a database")
    if case == "empty_duckdb":
        db = tmp_path / "other.duckdb"
        duckdb.connect(str(db)).close()
    gif = tmp_path / "out.gif"
    proc = cli("replay", "--db", str(db), "--trial", "999999", "--gif", str(gif), check=False)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert not gif.exists()
    if case != "unknown_trial":
        for args in (("analyze", "--db", str(db)), ("figures", "--db", str(db), "--out", str(tmp_path / "f"))):
            proc = cli(*args, check=False)
            assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert not (tmp_path / "f").exists()


def test_as_run_facts_name_each_text_versus_code_choice():
    from psl_repro.report import as_run_facts

    code = as_run_facts({"overt_history": "sensors", "fallback": "reference"},
                        {"train_skip": 20, "train_order": "rounds", "parent_choice": "last"})
    assert len(code) == 5 and all("(the authors' code;" in line for line in code)
    assert [line.split(" **")[0] for line in code] == ["overt_history", "train_skip", "train_order", "fallback",
                                                        "parent_choice"]
    text = as_run_facts({"overt_history": "events", "fallback": "search"}, {"train_skip": 0, "train_order": "shuffled"})
    assert all("not the authors' code" in line for line in text) and "row 4" in text[0] and "row 7" in text[3]
    assert text[4].startswith("parent_choice **best**") and "row 14" in text[4]  # ours, left out of params_json
    # a log from before the settings existed: what that code ran
    legacy = as_run_facts({}, {})
    assert legacy[0].startswith("overt_history **events**") and legacy[1].startswith("train_skip **0**")


def test_claims_table_near_the_top_computed_from_the_log(quick_run):
    from scipy import stats

    from analysis import verdicts as V

    md = (quick_run / "report.md").read_text(encoding="utf-8")
    lines = md.splitlines()
    k = lines.index("## Claims of Sections 7, 7.1 and 8")
    assert k < lines.index("## The paper's hypotheses (Section 6)")
    head = next(i for i in range(k, len(lines)) if lines[i].startswith("| claim |"))
    assert [c.strip() for c in lines[head].strip("|").split("|")][1:8] == ["§", "paper", "ours (95 % interval)", "judgement and sample", "verdict",
                                             "why (the rule)", "counted?"]
    rows = []
    for x in lines[head + 2:]:
        if not x.startswith("|"):
            break
        rows.append([c.strip() for c in x.strip("|").split("|")])
    assert all(r[5] in V.VERDICTS for r in rows)
    roles = [r[7] for r in rows]
    assert roles.count("counted") == 13 and any(x.startswith("derived") for x in roles)
    assert any(x.startswith("alternative") for x in roles)
    assert any(r[0].startswith("all demonstrations passed") for r in rows)  # Section 5's claim (issue 30 item 5)
    text = "\n".join(" ".join(r) for r in rows)
    for v in (paper.STORAGE_EXIT_S["covert"], paper.DELTA_WINDOWS_P, paper.ELEVATOR_TOTAL_S["overt"]):
        assert f"{v:g}" in text
    assert f"covert {paper.ANY_GOAL['covert']:.0%}, overt {paper.ANY_GOAL['overt']:.0%}" in text
    # H2 on the time to goal of both modes (issue 30 item 3), recomputed here by SQL and scipy
    con = duckdb.connect(str(quick_run / "log.duckdb"), read_only=True)
    d = con.execute("SELECT mode, CASE mode WHEN 'overt' THEN goal_time_s ELSE place_time_s END FROM trials "
                    "WHERE CASE mode WHEN 'overt' THEN outcome ELSE place_outcome END = 'correct'").fetchall()
    con.close()
    a = [x for m, x in d if m == "overt"]
    b = [x for m, x in d if m == "covert"]
    from analysis.results import p_text

    h2 = next(r for r in rows if r[0].startswith("H2"))
    if len(a) >= 2 and len(b) >= 2:
        assert f"Welch p = {p_text(stats.ttest_ind(b, a, equal_var=False).pvalue)}" in h2[3]
        assert ("covert longer" in h2[3]) == (sum(b) / len(b) > sum(a) / len(a))
    assert "durations" in h2[3]


def _same(a, b) -> bool:
    """Equal values, NaN equal to NaN, through dicts and lists."""
    import math

    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a):
        return math.isnan(b)
    return a == b  # an Outcome name equals its word


def test_claims_json_beside_the_report_is_the_logs_claims(quick_run):
    """claims.json (what a sweep keeps of each point) holds every field of every claim and part,
    equal to the claims computed from the log again; a wrong format is refused."""
    from dataclasses import asdict

    from analysis import claims as C

    got = C.from_json((quick_run / "claims.json").read_text(encoding="utf-8"))
    con = duckdb.connect(str(quick_run / "log.duckdb"), read_only=True)
    try:
        want = C.from_log(con)
    finally:
        con.close()
    assert len(got) == len(want) > 10
    assert _same([asdict(c) for c in got], [asdict(c) for c in want])
    assert any(p.at_margins for c in got for p in c.parts)  # the float keys came back as floats
    assert all(isinstance(m, float) for c in got for p in c.parts for m in p.at_margins)
    assert C.seed_table({0: got, 1: want}).equals(C.seed_table({0: want, 1: want}))
    with pytest.raises(ValueError, match="format 0, expected 1"):
        C.from_json('{"format": 0, "claims": []}')


def test_figures_link_their_example_runs_to_the_explorer(quick_run):
    """Figure 5's overt and covert examples, chosen by the figure's own rule, open side by side."""
    from paper_figures import fig05_laser_scans as f5

    md = (quick_run / "report.md").read_text(encoding="utf-8")
    con = duckdb.connect(str(quick_run / "log.duckdb"), read_only=True)
    trials = con.execute("SELECT * FROM trials").df()
    con.close()
    o, c = f5.choose(trials, "overt")[0], f5.choose(trials, "covert")[0]
    url = f"#a=trial:{int(o['trial_id'])}&step=0&b=trial:{int(c['trial_id'])}"
    assert f"overt trial {int(o['trial_id'])} beside covert trial {int(c['trial_id'])}" in md and url in md


@pytest.mark.slow
def test_figures_drawn_beside_the_analysis_give_the_serial_report(quick_run, tmp_path, monkeypatch):
    """run-all draws the figures in a worker process and in its own beside the analysis
    (docs/performance.md, Report); drawn one after another in one process from the same log, they
    give the same PNGs byte for byte and the same report.md, apart from its run-time line."""
    from psl_repro import eventlog, report

    monkeypatch.setattr(report.figures, "FIGURE_WORKERS", 0)
    con = eventlog.open_log(quick_run / "log.duckdb", read_only=True)
    try:
        md, _ = report.write_report(con, tmp_path)
    finally:
        con.close()
    pngs = sorted(p.name for p in (quick_run / "figures").glob("*.png"))
    assert pngs == sorted(p.name for p in (tmp_path / "figures").glob("*.png")) and len(pngs) == 11
    for name in pngs:
        assert (quick_run / "figures" / name).read_bytes() == (tmp_path / "figures" / name).read_bytes(), name
    ours, serial = ([x for x in p.read_text(encoding="utf-8").splitlines() if not x.startswith("Run time:")]
                    for p in (quick_run / "report.md", md))
    assert ours == serial and len(ours) == len((quick_run / "report.md").read_text(encoding="utf-8").splitlines()) - 1


def test_reading_every_figures_frames_needs_no_matplotlib(quick_log):
    """The report's own process reads each figure's frames while a worker draws; it imports
    matplotlib only if it draws a figure itself (docs/performance.md, Report)."""
    import subprocess
    import sys

    code = ("import sys\n"
            "from psl_repro import eventlog, report\n"
            "from paper_figures.common import Log\n"
            f"con = eventlog.open_log({str(quick_log)!r}, read_only=True)\n"
            "log = Log(con)\n"
            "for name in report.figure_names(con):\n"
            "    if name not in report.FROM_PARTS + report.FROM_RESULTS:\n"
            "        __import__(f'paper_figures.{name}', fromlist=['frames']).frames(log)\n"
            "print(len(report.figure_names(con)), 'matplotlib' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["11", "False"]


def test_the_figure_worker_let_go_early_is_gone_when_the_report_is(quick_log, tmp_path):
    """results() shuts the pool down once the last figure is in, so that the worker exits while
    the report is written; leaving the drawing still waits for it (no worker outlives it)."""
    import multiprocessing as mp

    from paper_figures.common import Log
    from psl_repro import eventlog, report

    con = eventlog.open_log(quick_log, read_only=True)
    try:
        with report.Drawing(tmp_path, workers=1) as drawing:
            drawing.add("fig04_environment", Log(con))
            (worker,) = drawing.pool._processes.values()
            out = drawing.results()
            assert drawing.closer is not None
        assert out["fig04_environment"][0].is_file()
        assert not worker.is_alive() and worker.exitcode == 0 and worker not in mp.active_children()
    finally:
        con.close()


@pytest.mark.slow
def test_the_api_draws_what_the_figures_command_draws(quick_log, tmp_path, monkeypatch):
    """api.figures and api.report are what `figures` and `figures --report` call (psl_repro/api.py),
    here with two of the figures (every figure is drawn by the figures command's test and the
    serial report's)."""
    from psl_repro import api
    from psl_repro.report import figures as F

    monkeypatch.setattr(F, "FIGURES", ("fig04_environment", "fig09_execution_times"))
    monkeypatch.setattr(F, "DIAGNOSTICS", ())
    figs = api.figures(quick_log, tmp_path / "f")
    assert list(figs) == ["fig04_environment", "fig09_execution_times"]
    assert all(p is not None and p.parent == tmp_path / "f" and p.stat().st_size > 0 for p, _ in figs.values())
    md, htm = api.report(quick_log, tmp_path / "r")
    text = md.read_text(encoding="utf-8")
    assert md == tmp_path / "r" / "report.md" and htm.is_file() and "## Figures" in text
    assert "figures/fig09_execution_times.png" in text and "figures/fig05_laser_scans.png" not in text


def test_exit_1_is_a_failed_check_and_2_bad_usage(monkeypatch, tmp_path, capsys):
    """A check the user asked to enforce that fails (--strict-verify, a failed sweep point, bench
    --enforce) exits 1 with one line; a typo exits 2."""
    import sys
    import types

    from psl_repro import api, benches, cli
    from psl_repro.errors import CheckFailed
    from psl_repro.sweep import run as sweep_run

    def failed_check(*args, **kwargs):
        raise CheckFailed("demonstration check failed: GoOut 5/10 correct")

    monkeypatch.setattr(api, "run_all", failed_check)
    assert cli.main(["run-all", "--profile", "quick", "--strict-verify", "--out", str(tmp_path / "r")]) == 1
    assert capsys.readouterr().err.strip() == "error: demonstration check failed: GoOut 5/10 correct"
    assert cli.main(["run-all", "--seed", "-1", "--out", str(tmp_path / "r")]) == 2
    capsys.readouterr()
    # a sweep with a failed point: written, then exit 1
    monkeypatch.setattr(sweep_run, "run_sweep", lambda grid, out, **kw: out)
    monkeypatch.setattr(sweep_run, "failed_points", lambda out: 2)
    grid = tmp_path / "g.toml"
    grid.write_text("")
    assert cli.main(["sweep", "--grid", str(grid), "--out", str(tmp_path / "s")]) == 1
    assert "2 point(s) did not finish" in capsys.readouterr().err
    # bench: a MISSED target fails only with --enforce
    fake = types.ModuleType("fake_bench")
    fake.run = lambda **kw: print(benches.target(2.0, 1.0))
    monkeypatch.setitem(sys.modules, "fake_bench", fake)
    monkeypatch.setitem(benches.BENCHMARKS, "fake", "fake_bench")
    monkeypatch.setattr(benches, "calibrate", lambda: 1.0)
    assert cli.main(["bench", "fake"]) == 0 and "MISSED" in capsys.readouterr().out
    assert cli.main(["bench", "fake", "--enforce"]) == 1
    assert "1 target(s) MISSED" in capsys.readouterr().err


def test_figures_help_names_the_figures_that_exist():
    from psl_repro import cli
    from psl_repro.report.figures import FIGURES, RECOGNITION_FIGURES

    text = cli._figures_help()
    for name in FIGURES + RECOGNITION_FIGURES:
        assert str(int(name[3:5])) in text
    assert "4-11" not in text and "take" in text


def test_figure_parts_hands_each_part_over_as_it_is_done(quick_log):
    """analyse queues Figures 10-11 and the diagnostics as their parts come (report.PART_OF): every
    part that a figure draws is handed over once, storage room first, and is the part returned."""
    from analysis import install_views, results as R
    from psl_repro import eventlog, report

    con = eventlog.open_log(quick_log, read_only=True)
    try:
        install_views(con)
        got = []
        parts = R.figure_parts(con, ready=lambda key, part: got.append((key, part)))
    finally:
        con.close()
    assert [k for k, _ in got][0] == "storage" and sorted(k for k, _ in got) == sorted(set(report.PART_OF.values()))
    assert all(parts[k] is p for k, p in got)


def test_the_takeover_from_run_alls_model_in_memory_is_the_one_from_its_file(quick_log, tmp_path):
    """run-all hands the report the model it trained (report.finish_run's ``learned``) instead of
    loading model.npz again: the take-over's diagnosis from the retrained model in memory (the same
    model: ensure_model checks its file against the logged id) equals the one from the log's file."""
    import json
    from types import SimpleNamespace

    import pandas as pd

    from analysis import takeover
    from psl_repro import eventlog, experiment as X
    from psl_repro.demos.record import load_demos
    from psl_repro.trials.from_demos import demo_places, used_demos

    con = eventlog.open_log(quick_log, read_only=True)
    try:
        meta = dict(con.execute("SELECT key, value FROM meta").fetchall())
        config = X.RunConfig(profile="quick")  # quick_run's (tests/conftest.py)
        demos = used_demos(load_demos(con), json.loads(meta["config_json"]).get("demos_per_behavior", 4))
        psl, _, _ = X.ensure_model(con, meta["run_id"], demos, config.resolved_profile(), 0, tmp_path,
                                   lambda line: None, False, config)  # retrained: not the file's object
        mem = takeover.diagnose(con, learned=SimpleNamespace(psl=psl, places=demo_places(demos)))
        loaded = takeover.diagnose(con)
    finally:
        con.close()
    assert loaded["model"] and mem["model"] and len(loaded["runs"]) and "p_leave" in loaded["runs"]
    pd.testing.assert_frame_equal(mem["runs"], loaded["runs"])
    assert mem["routes"].keys() == loaded["routes"].keys() and loaded["routes"]
    for b in loaded["routes"]:
        pd.testing.assert_frame_equal(mem["routes"][b], loaded["routes"][b])


def test_compute_hands_figure_7_its_goal_rates_before_the_rest(quick_log):
    """results.compute hands over the judged goal rates as soon as they are done (``ready``), and
    Figure 7's frames from them are those from the finished results (docs/performance.md, Report)."""
    import pandas as pd

    from analysis import install_views, results as R
    from paper_figures import fig07_goal_rates as F7
    from paper_figures.common import Log
    from psl_repro import eventlog

    con = eventlog.open_log(quick_log, read_only=True)
    try:
        install_views(con)
        got = []
        r = R.compute(con, ready=lambda key, part: got.append((key, part)))
        early = Log(con)
        early.add(judged=got[0][1])
        a, b = F7.frames(early), F7.frames(Log(con, r))
    finally:
        con.close()
    assert [k for k, _ in got] == ["judged"] and got[0][1]["judged"] is r.judged and got[0][1]["seed"] == r.seed
    for key in ("rates", "overall", "path_rates", "path_all", "trials"):
        pd.testing.assert_frame_equal(a[key], b[key])


def _deep_equal(a, b) -> bool:
    """Equal parts: frames, arrays, dicts and lists of them, NaN equal to NaN."""
    import numpy as np
    import pandas as pd

    if isinstance(a, pd.DataFrame) or isinstance(a, pd.Series):
        return type(a) is type(b) and a.equals(b)
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_deep_equal(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_deep_equal(x, y) for x, y in zip(a, b))
    return _same(a, b)


def test_early_parts_read_only_their_runs_and_wait_for_all_of_them(quick_log, tmp_path):
    """report.Early (run-all's parts done beside the trials): its trials come first, a group is done
    only once all its trials are written (the take-over also once the check is logged), and its
    parts, computed from a log that holds nothing else, are the parts of the whole log
    (docs/performance.md, Report)."""
    import shutil

    from analysis import distortions, lost_match, takeover
    from psl_repro.report.figures import Early
    from psl_repro.trials.conditions import PROFILES, trial_list
    from psl_repro.world.floorplan import load_map

    full = duckdb.connect(str(quick_log), read_only=True)
    want = {"abbreviation": distortions.abbreviation(full), "storage": distortions.storage_room(full),
            "losses": lost_match.from_log(full), "takeover": takeover.diagnose_or_why(full)}
    full.close()
    assert want["takeover"]["available"] and len(want["losses"])
    specs = trial_list(load_map(), PROFILES["quick"], 0)
    queued = []

    class Drawing:  # what Early hands the figures to
        def queue(self, name, frames):
            queued.append(name)

    for name in ("log.duckdb", "model.npz"):
        shutil.copy(quick_log.parent / name, tmp_path / name)
    con = duckdb.connect(str(tmp_path / "log.duckdb"))
    try:
        early = Early(con, Drawing(), specs)
        groups = [set(ids) for _, ids, _ in early.groups]
        assert len(groups) == 5 and all(groups)
        assert groups[3] == groups[4] == {s.trial_id for s in specs if s.mode == "overt"}
        first = [s.trial_id for s in early.order(list(reversed(specs)))][:len(set().union(*groups[:3]))]
        assert set(first) == set().union(*groups[:3])
        keep = groups[0] | groups[1]  # the abbreviation's runs and the storage room's: the others are gone
        tables = ("trial_events", "context_signals", "trials")
        for t in tables:
            con.execute(f"DELETE FROM {t} WHERE trial_id NOT IN ({', '.join(map(str, keep))})")
        *head, last = sorted(groups[0])
        early.wrote(head)
        assert early.parts == {} and queued == []  # not yet whole
        early.wrote([last])
        assert list(early.parts) == ["abbreviation"] and queued == ["fig11_bed_elevator"]
        early.wrote(groups[1])
        assert list(early.parts) == ["abbreviation", "storage"] and queued[-1] == "fig10_storage_room"
        con.execute(f"ATTACH '{quick_log}' AS whole (READ_ONLY)")  # the overt runs back, the covert ones not
        back = ", ".join(map(str, groups[3] - keep))
        for t in tables:
            con.execute(f"INSERT INTO {t} SELECT * FROM whole.{t} WHERE trial_id IN ({back})")
        con.execute("DETACH whole")
        early.wrote(groups[2] & groups[3])
        assert "losses" not in early.parts  # Figures 5-6 need the covert bed-kitchen runs too
        early.wrote(groups[3])
        assert list(early.parts)[2:] == ["losses"] and queued[-1] == "diag_lost_matches"
        early.check_logged()  # the take-over reads the demonstration check's failed runs too
        assert list(early.parts)[3:] == ["takeover"] and queued[-1] == "diag_takeover"
        for key in want:
            assert _deep_equal(early.parts[key], want[key]), key
    finally:
        con.close()


def test_a_drawing_entered_twice_keeps_its_one_worker(tmp_path):
    """report.start_early enters the run's Drawing before the trials and finish_run's ``with``
    enters it again: the same pool and feeders, not a second worker beside the first."""
    from psl_repro.report.figures import Drawing

    d = Drawing(tmp_path, workers=1)
    with d:
        pool, feeders = d.pool, list(d.feeders)
        with d as again:
            assert again is d and d.pool is pool and d.feeders == feeders
    assert d.closed
