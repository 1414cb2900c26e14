"""The end of ``run-all``: install the analysis views, print the key tables, draw every figure
and write ``report.md`` and ``report.html`` (figures embedded). Reads only the log.

Three parts: the figure scheduler (:mod:`.figures`), the renderer (:mod:`.render`) and the
sections (:mod:`.sections`), each a function of one typed :class:`ReportInputs` (:mod:`.inputs`).
"""

from __future__ import annotations

import importlib
import threading
import time
from pathlib import Path

from psl_repro.report.figures import (CAPTIONS, DIAGNOSTICS, DRAW_ORDER, FIGURE_WORKERS, FIGURES, FROM_PARTS,
                                      FROM_RESULTS, GOALLESS_FIGURES, PART_OF, RECOGNITION_FIGURES, Drawing, Early,
                                      analyse, draw_figures, figure_names)
from psl_repro.report.inputs import ReportInputs, gather
from psl_repro.report.render import Doc, write_text

#: the claims table as JSON (analysis.claims.to_json) beside report.md: for scripts, and for a
#: sweep, which keeps each point's instead of judging its log again
CLAIMS_FILE = "claims.json"

#: imported when first used (pandas and the analysis): the command line reads the figure names
#: from this package at start-up, and starts faster without them
_SECTION_NAMES = ("GOALLESS_SECTIONS", "SECTIONS", "as_run_facts", "captions", "explore_links", "overt_partner",
                  "run_time_parts")


def __getattr__(name: str):
    if name in _SECTION_NAMES:
        return getattr(importlib.import_module("psl_repro.report.sections"), name)
    if name == "sections":
        return importlib.import_module("psl_repro.report.sections")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = ["CAPTIONS", "CLAIMS_FILE", "DIAGNOSTICS", "DRAW_ORDER", "FIGURES", "FIGURE_WORKERS", "FROM_PARTS", "FROM_RESULTS",
           "GOALLESS_FIGURES", "GOALLESS_SECTIONS", "PART_OF", "RECOGNITION_FIGURES", "SECTIONS", "Doc", "Drawing",
           "Early", "ReportInputs", "analyse", "as_run_facts", "build", "captions", "draw_figures", "explore_links",
           "figure_names", "finish_run", "start_early", "gather", "overt_partner", "run_time_parts", "write_report", "write_text"]


def build(inputs: ReportInputs, sections=None) -> Doc:
    """The report's blocks: each of ``sections`` (default: SECTIONS, or GOALLESS_SECTIONS for a
    log without goals) in order, each reading ``inputs`` alone."""
    from psl_repro.report.sections import GOALLESS_SECTIONS, SECTIONS

    d = Doc()
    for section in sections or (GOALLESS_SECTIONS if inputs.goalless else SECTIONS):
        section(d, inputs)
    return d


def write_report(con, out: Path, say=print, results=None, analysis_seconds: float | None = None,
                 drawing: Drawing | None = None) -> tuple[Path, Path]:
    """Compute, draw and write the report into ``out`` (figures under ``out/figures``); without
    ``results`` the figures are drawn beside the analysis (:func:`analyse`).

    With precomputed ``results``, ``analysis_seconds`` is the time they took (None: unknown); with
    their ``drawing`` (analyse's), the figures come from it instead of draw_figures."""
    from analysis import data, install_views

    out = Path(out)
    if results is None:
        with Drawing(out / "figures") as beside:
            r, seconds = analyse(con, beside)
            return write_report(con, out, say, results=r, analysis_seconds=seconds, drawing=beside)
    install_views(con)
    inputs = gather(con, results, data.plan_from_log(con))  # while the figures are drawn
    t1 = time.perf_counter()
    inputs.figures = (draw_figures(con, out / "figures", results) if drawing is None
                      else drawing.results(figure_names(con)))
    inputs.timing = {"analysis": analysis_seconds, "figures": time.perf_counter() - t1}
    doc = build(inputs)
    out.mkdir(parents=True, exist_ok=True)
    md, htm = out / "report.md", out / "report.html"
    write_text(md, doc.markdown(out))
    write_text(htm, doc.html(f"psl_repro report {results.run.get('run_id') or ''}"))
    from analysis import claims

    write_text(out / CLAIMS_FILE, claims.to_json(results.claims))
    return md, htm


#: what the report's process imports that the trials do not need (the statistics above all,
#: scipy.stats: about 0.6-1.3 s): imported beside the trials by :func:`start_early`
EARLY_IMPORTS = ("pandas", "scipy.stats", "scipy.spatial", "analysis.results", "analysis.claims",
                 "analysis.coherence", "analysis.lost_match", "analysis.takeover", "paper_figures.common",
                 "psl_repro.report.sections")
#: the figures that need only the demonstrations: drawn while the trials run
EARLY_FIGURES = ("fig04_environment",)


def _import_early() -> None:
    for name in EARLY_IMPORTS:
        try:
            importlib.import_module(name)
        except Exception:  # the report imports it again and says what is wrong
            return


def start_early(con, out: Path, specs, written=(), learned=None, checked: bool = False,
                workers: int | None = None) -> Early:
    """The report's start, made before the trials (run-all with two or more workers): the
    figure worker is spawned and imports while the trials run, the figures that need only the
    demonstrations (EARLY_FIGURES) are queued, this process imports the analysis in a thread of
    its own, and the parts that need only some trials are done once those are written
    (:class:`Early`: run its ``order`` over ``specs``, tell its ``wrote`` each batch written;
    ``written``: the trials already in the log; ``learned``: the trial context the trials run with,
    for the take-over's diagnosis; ``checked``: the demonstration check's result is in the log
    already, or none will come, else tell its ``check_logged``). Hand it to :func:`finish_run`; on an error,
    leave its ``drawing`` as a context manager is left (``__exit__``), which stops the worker
    (docs/performance.md, Report)."""
    from paper_figures.common import Log

    drawing = Drawing(Path(out) / "figures", workers).__enter__()
    try:
        log = Log(con)
        for name in EARLY_FIGURES:
            drawing.add(name, log)
        early = Early(con, drawing, specs, written, learned, checked)
    except BaseException as exc:
        drawing.__exit__(type(exc), exc, exc.__traceback__)
        raise
    threading.Thread(target=_import_early, name="report-imports", daemon=True).start()
    return early


def finish_run(con, out: Path, say=print, workers: int | None = None, learned=None,
               early: Early | None = None) -> None:
    """The analysis with the figures drawn beside it (:func:`analyse`), its printed tables and the
    report. The report's "figures" time is what the figures add after the analysis. ``workers``:
    figure worker processes (default FIGURE_WORKERS; 0: drawn in this process after the analysis).
    ``learned``: the trial context the log's trials ran with (run-all's, its model in memory), so
    that the take-over's diagnosis does not load the model file again; None: it is loaded.
    ``early``: :func:`start_early`'s, started before the trials (its workers and what it did are used)."""
    t0 = time.perf_counter()
    with early.drawing if early is not None else Drawing(Path(out) / "figures", workers) as drawing:
        # first: the worker imports while this process does
        from analysis import recognition as AR, results as R

        r, t_analysis = analyse(con, drawing, learned, early)
        if AR.goalless(r.trials):  # λ modes all, recognition: no goal to judge (docs/recognition.md)
            say("where the robot goes from each start (λ mode " + ", ".join(AR.lambda_modes(r.trials)) + "):")
            say(AR.reached_shares(r.trials, seed=r.seed).to_string(index=False))
        else:
            R.print_tables(r, say)
        md, htm = write_report(con, out, say, results=r, analysis_seconds=t_analysis, drawing=drawing)
    say(f"report: {md} and {htm} ({time.perf_counter() - t0:.1f} s)")
