"""The report's figure scheduler: which figures a log can show, their captions, and the
:class:`Drawing` that draws them in a worker process beside the analysis (docs/performance.md,
Report). Reads only the log.
"""

from __future__ import annotations

import concurrent.futures as cf
import importlib
import multiprocessing as mp
import threading
import time
import traceback
from pathlib import Path

from psl_repro import crash

FIGURES = ("fig04_environment", "fig05_laser_scans", "fig06_context_signals", "fig07_goal_rates",
           "fig08_covert_failures", "fig09_execution_times", "fig10_storage_room", "fig11_bed_elevator")
CAPTIONS = {
    "fig04_environment": "Figure 4: the floor plan, its numbered areas and the demonstrated paths.",
    "fig05_laser_scans": "Figure 5: bed → kitchen, laser scans along the path; overt real scans at the true poses, "
                         "covert generated scans at the reconstructed (dead-reckoned) poses; dotted: the imagined-place "
                         "track (where the demonstrations recorded each predicted percept). Each example is the "
                         "median-time correct run by the headline judgement (overt: true path, covert: imagined place).",
    "fig06_context_signals": "Figure 6: per-context prediction error δ and confidence γ over time in the runs of Figure 5.",
    "fig07_goal_rates": "Figure 7: goal-reach frequencies per condition and mode, overt by the true path, covert by the "
                        "imagined place (the headline judgement); diamonds: the covert dead-reckoned path's correct rate.",
    "fig08_covert_failures": "Figure 8: examples of covert runs that failed or reached another goal by the imagined "
                             "place; solid: the dead-reckoned path, dotted: the imagined-place track.",
    "fig09_execution_times": "Figure 9: overt against covert time to goal per condition (the correct goal first "
                             "reached: overt by the true path, covert by the imagined place; correct runs); grey "
                             "ticks: the durations of all runs, which our end rules set.",
    "fig10_storage_room": "Figure 10: storage → TV: paths (dotted: imagined places), matching hypotheses over time "
                          "and δ in the storage room.",
    "fig11_bed_elevator": "Figure 11: bed → elevator: the dead-reckoned path and the imagined-place track, a jump "
                          "ahead of the imagined places in the covert run of median jump time (magnified: places as "
                          "points coloured by time), and the resemblance to the elevator-approach percepts.",
    "diag_lost_matches": "Diagnostic (not in the paper): where overt runs first lose their match, joined to the "
                         "nearest demonstrated event, and which dimensions that event missed (docs/world.md).",
}
CAPTIONS["diag_takeover"] = (
    "Diagnostic (not in the paper): the demonstrated condition with the most lost overt runs. Left: its route "
    "(first demonstration) coloured by the power share of hypotheses whose targets come from other behaviours' "
    "demonstrations, for a robot driving it exactly; where each lost run's take-over began (open circles) and where "
    "it turned away from the route (crosses, by the goal reached); where the demonstration check's failed runs turned "
    "away (triangles). Middle: matching hypotheses per origin along the route. Right: who drew the targets in the 2 s "
    "before each lost run turned away (analysis/takeover.py).")
CAPTIONS["diag_coherence"] = (
    "Diagnostic (not in the paper): covert coherence per start. Left: the share of the first 10 imagined places "
    "in the start room, overt and covert, beside the share of the demonstration events matching e_1 that were "
    "recorded there; middle: imagined-place jumps per run; right: when the run leaves its start room, by the path "
    "and by the imagined place (analysis/coherence.py, docs/coherence.md).")
DIAGNOSTICS = ("diag_lost_matches", "diag_takeover", "diag_coherence")
#: drawn when the log holds recognize results (docs/recognition.md)
RECOGNITION_FIGURES = ("fig12_recognition_gamma", "fig13_recognition_sigma")
CAPTIONS.update({
    "fig12_recognition_gamma": "Figure 12 (not in the paper): δ and γ per context while a held-out demonstration is "
                               "shown (leave-one-out, at the best σ), one per behaviour: the one of median time to "
                               "recognition; dotted: from here on the largest γ stays the true behaviour's.",
    "fig13_recognition_sigma": "Figure 13 (not in the paper): recognition of the held-out demonstrations against σ "
                               "(eq. 15) per learner: final accuracy, share of steps right, median time to "
                               "recognition (dashed: the 40 % target).",
})
#: goal-free figures: what a log of λ mode all or recognition can show (the others judge a goal)
GOALLESS_FIGURES = ("fig04_environment",)


def figure_names(con) -> tuple[str, ...]:
    """The figures a log can show: Figures 4-11 and the diagnostic, or only the goal-free ones for a log
    without goals (λ modes all, recognition); Figures 12-13 when it holds recognize results."""
    from analysis import recognition as AR

    row = con.execute("SELECT count(*), count(goal_area) FROM trials").fetchone()
    names = GOALLESS_FIGURES if row[0] and not row[1] else FIGURES + DIAGNOSTICS
    return names + (RECOGNITION_FIGURES if AR.has_results(con) else ())


#: Worker processes that draw figures beside this one, which draws too once its own work is done:
#: two drawers for two cores, and one worker to start (docs/performance.md, Report).
FIGURE_WORKERS = 1
#: Figures drawn from analysis.results.figure_parts, and from the whole analysis (the others need only the log).
FROM_PARTS = ("fig10_storage_room", "fig11_bed_elevator", "diag_lost_matches", "diag_takeover", "diag_coherence")
#: the part of results.figure_parts each of them draws: queued as soon as that part is done
PART_OF = {"fig10_storage_room": "storage", "fig11_bed_elevator": "abbreviation", "diag_lost_matches": "losses",
           "diag_takeover": "takeover", "diag_coherence": "coherence"}
#: its goal rates are the analysis' (paper_figures/fig07_goal_rates.py): queued as soon as
#: results.compute has them, while the rest of it is computed
FROM_RESULTS = ("fig07_goal_rates",)
#: Slowest first, so that the last figures to start are short ones (about 0.4-1 s each on the paper profile).
DRAW_ORDER = ("fig10_storage_room", "fig05_laser_scans", "fig11_bed_elevator", "fig08_covert_failures",
              "fig06_context_signals", "diag_lost_matches", "diag_takeover", "diag_coherence", "fig04_environment", "fig09_execution_times",
              "fig07_goal_rates")


def draw_figures(con, out_dir: Path, results=None, workers: int | None = None) -> dict[str, tuple[Path | None, str]]:
    """Every figure into ``out_dir``; a figure that fails is reported, not fatal. ``workers``: figure
    worker processes (default FIGURE_WORKERS; 0: all drawn in this process)."""
    from paper_figures.common import Log

    names = figure_names(con)
    with Drawing(out_dir, workers) as drawing:
        log = Log(con, results)
        for name in names:
            drawing.add(name, log)
        return drawing.results()


def _render(name: str, frames: dict, out_dir: Path) -> tuple[Path | None, str]:
    """One figure from its frames (in a worker or here); a full disk is raised, other errors reported."""
    try:
        return Path(importlib.import_module(f"paper_figures.{name}").render(frames, out_dir)), ""
    except Exception as exc:  # a broken figure must not lose the report
        if crash.disk_full(exc):  # but a full disk stops the report: one line (docs/failure.md)
            raise
        traceback.print_exc()
        return None, f"{type(exc).__name__}: {exc}".splitlines()[0]


def _warm() -> None:
    """A worker's first task: import what drawing needs, before the first figure arrives."""
    for name in FIGURES + DIAGNOSTICS:  # light: matplotlib is imported where a figure is drawn
        importlib.import_module(f"paper_figures.{name}")
    importlib.import_module("paper_figures.style").preload()


class Drawing:
    """Figures drawn from frames read here: this process keeps the log (its only connection) and
    runs each figure's ``frames(log)``; ``render`` runs in a spawned worker process, or here once
    :meth:`results` is called (docs/performance.md, Report). Each worker is fed one figure at a
    time by a thread of its own, so whatever no worker has started is left for this process;
    both take the slowest first (DRAW_ORDER). A figure's PNG does not depend on where it is drawn."""

    def __init__(self, out_dir: Path, workers: int | None = None):
        self.out_dir = Path(out_dir)
        self.workers = FIGURE_WORKERS if workers is None else workers
        self.pool = None
        self.names: list[str] = []  # in the order added
        self.todo: list[tuple[int, str, dict]] = []  # not started: (rank, name, frames), by rank
        self.done: dict = {}  # name -> (path, error) or the exception the worker raised
        self.feeders: list[threading.Thread] = []
        self.closed = False
        self.cv = threading.Condition()
        self.closer: threading.Thread | None = None  # shuts the pool down once results() has every figure
        self.entered = False

    def __enter__(self):
        if self.entered:  # report.start_early's, entered before the trials: finish_run enters it again
            return self
        self.entered = True
        if self.workers:
            from psl_repro.workers import exit_with_parent, signals_deferred

            with signals_deferred():  # a Ctrl-C while the workers start lands after it (docs/failure.md)
                self.pool = cf.ProcessPoolExecutor(self.workers, mp_context=mp.get_context("spawn"),
                                                   initializer=exit_with_parent)
                for _ in range(self.workers):  # started now: they import while this process reads frames
                    self.pool.submit(_warm)
            for _ in range(self.workers):
                self.feeders.append(threading.Thread(target=self._feed, name="figure-feeder", daemon=True))
                self.feeders[-1].start()
        return self

    def __exit__(self, kind, exc, tb):
        with self.cv:
            self.closed = True
            self.todo.clear()
            self.cv.notify_all()
        if self.pool is not None:
            if exc is None or crash.disk_full(exc):
                if self.closer is not None:  # started by results(): no worker outlives the report
                    self.closer.join()
                else:
                    self.pool.shutdown(wait=True)  # the figures being drawn finish: none is left half-written
            else:  # Ctrl-C, SIGTERM, an error: no worker outlives the report
                from psl_repro.workers import stop_pool

                stop_pool(self.pool)
                if self.closer is not None:
                    self.closer.join(timeout=5)
        for t in self.feeders:
            t.join()
        return False

    def add(self, name: str, log) -> None:
        """Read figure ``name``'s frames from ``log`` (paper_figures.common.Log) and queue it."""
        try:
            frames = importlib.import_module(f"paper_figures.{name}").frames(log)
        except Exception as exc:  # as a failed render: reported, not fatal
            if crash.disk_full(exc):
                raise
            traceback.print_exc()
            self.names.append(name)
            self.done[name] = (None, f"{type(exc).__name__}: {exc}".splitlines()[0])
            return
        self.queue(name, frames)

    def queue(self, name: str, frames: dict) -> None:
        """Queue figure ``name`` drawn from ``frames`` (its module's ``frames(log)``)."""
        self.names.append(name)
        rank = DRAW_ORDER.index(name) if name in DRAW_ORDER else len(DRAW_ORDER)
        with self.cv:
            self.todo.append((rank, name, frames))
            self.todo.sort(key=lambda job: job[0])  # stable: equal ranks keep the order added
            self.cv.notify()

    def _take(self, wait: bool):
        with self.cv:
            while wait and not self.todo and not self.closed:
                self.cv.wait()
            return self.todo.pop(0) if self.todo else None

    def _feed(self) -> None:
        """One worker's feeder: the next figure once the worker is free, until results() is called and
        nothing is left."""
        while (job := self._take(wait=True)) is not None:
            _, name, frames = job
            try:
                out = self.pool.submit(_render, name, frames, self.out_dir).result()
            except BaseException as exc:  # a full disk, or the worker gone: results() decides
                out = (exc, frames)
            with self.cv:
                self.done[name] = out
                self.cv.notify_all()

    def results(self, order=None) -> dict[str, tuple[Path | None, str]]:
        """Every figure added, in ``order`` (default: as added): what no worker has started is drawn
        here, slowest first, then the workers' figures are waited for."""
        with self.cv:
            self.closed = True
            self.cv.notify_all()
        while (job := self._take(wait=False)) is not None:
            _, name, frames = job
            self.done[name] = _render(name, frames, self.out_dir)
        with self.cv:
            self.cv.wait_for(lambda: all(n in self.done for n in self.names))
        if self.pool is not None and self.closer is None:  # nothing left to draw: the workers exit
            # while the report is written, and __exit__ waits for this thread
            self.closer = threading.Thread(target=self.pool.shutdown, name="figure-pool-closer", daemon=True)
            self.closer.start()
        out = {}
        for name in [n for n in order if n in self.done] if order is not None else self.names:
            res = self.done[name]
            if isinstance(res[0], BaseException):
                exc, frames = res
                if crash.disk_full(exc) or not isinstance(exc, Exception):
                    raise exc
                res = _render(name, frames, self.out_dir)  # the worker failed, not the figure: draw it here
            out[name] = res
        return out


def _early_groups():
    """What can be done while the other trials run (:class:`Early`): (the figure_parts keys it
    computes, which trials it reads, the figures it then queues). Each reads only the runs its test
    selects: the bed → elevator runs (the abbreviation), every run from the storage room (the
    storage room's tests cover every such run), the bed → kitchen runs (Figures 5 and 6), the
    overt runs (the first losses), and the overt runs with the demonstration check's result (the
    take-over, which also reads the check's failed runs: :meth:`Early.check_logged`)."""
    from analysis.distortions import ABBREVIATION, STORAGE
    from paper_figures.fig05_laser_scans import CONDITION

    def goal(s):
        return s.condition.goal_area is not None

    return ((("abbreviation",), lambda s: s.condition.name == f"{ABBREVIATION[0]}-{ABBREVIATION[1]}",
             ("fig11_bed_elevator",)),
            (("storage",), lambda s: goal(s) and s.condition.start_area == STORAGE[0], ("fig10_storage_room",)),
            ((), lambda s: s.condition.name == CONDITION, ("fig05_laser_scans", "fig06_context_signals")),
            (("losses",), lambda s: goal(s) and s.mode == "overt", ("diag_lost_matches",)),
            (("takeover",), lambda s: goal(s) and s.mode == "overt", ("diag_takeover",)))


#: the parts that read the demonstration check's result too: done only once it is logged
AFTER_CHECK = ("takeover",)


class Early:
    """The parts of the report that need only some trials, done as soon as those are in the log
    while the others still run (run-all with two or more workers; docs/performance.md, Report):
    :meth:`order` puts those trials first, :meth:`wrote` is told each batch written, and each
    group, once all its trials are written, computes its part of results.figure_parts and queues
    its figures in ``drawing``. A part or figure that fails here is simply left to the report,
    which computes it again and says what went wrong. Each group reads the log through a
    ``Log`` of its own, so nothing read before the last trial reaches the other figures."""

    def __init__(self, con, drawing: Drawing, specs, written=(), learned=None, checked: bool = False):
        self.con, self.drawing, self.learned = con, drawing, learned
        self.parts: dict = {}  # figure_parts key -> its part
        self.written = set(written)
        self.checked = checked  # the demonstration check's result is in the log (or none will come)
        self.groups = [(keys, {s.trial_id for s in specs if pick(s)}, figs) for keys, pick, figs in _early_groups()]
        self.groups = [g for g in self.groups if g[1]]
        if self.groups:
            self.wrote(())  # a resumed run may hold a group whole already

    def order(self, specs: list) -> list:
        """``specs`` with each group's trials first (groups in order, each in spec order): they are
        all in the log soonest. Where a trial runs does not change what it logs."""
        rank = {}
        for i, (_, ids, _) in enumerate(self.groups):
            for t in ids:
                rank.setdefault(t, i)
        return sorted(specs, key=lambda s: rank.get(s.trial_id, len(self.groups)))  # stable

    def wrote(self, trial_ids) -> None:
        """Trials ``trial_ids`` are in the log: every group now whole is done."""
        self.written.update(trial_ids)
        left = []
        for key, ids, figs in self.groups:
            if ids <= self.written and (self.checked or not set(key) & set(AFTER_CHECK)):
                self._do(key, figs)
            else:
                left.append((key, ids, figs))
        self.groups = left

    def check_logged(self) -> None:
        """The demonstration check's result is in the log now (or the run has none): the parts
        that read it (AFTER_CHECK) may be done once their trials are written."""
        self.checked = True
        self.wrote(())

    def _do(self, keys, figs) -> None:
        from analysis.results import compute_part
        from paper_figures.common import Log

        log = Log(self.con)
        try:
            got = {key: compute_part(key, self.con, log.plan(), self.learned) for key in keys}
            log.add(**got)
            frames = {f: importlib.import_module(f"paper_figures.{f}").frames(log) for f in figs}
        except Exception as exc:  # the report computes it again, and reports the error there
            if crash.disk_full(exc):
                raise
            return
        self.parts.update(got)
        for f, fr in frames.items():
            self.drawing.queue(f, fr)


def analyse(con, drawing: Drawing, learned=None, early: Early | None = None):
    """``(results.compute, its seconds)`` with the figures drawn beside it: those that need only the
    log from the start, Figures 10-11 and the diagnostics each once its part of results.figure_parts is done, Figure 7
    as soon as results.compute has its goal rates (docs/performance.md, Report). ``drawing.results()`` then waits for them.
    ``learned``: the trial context the log's trials ran with, if held in memory (results.figure_parts).
    ``early``: the parts and figures :class:`Early` did while the trials ran (not done again)."""
    from analysis import install_views, results as R
    from paper_figures.common import Log

    install_views(con)
    log = Log(con)
    names = figure_names(con)
    for name in names:
        if name not in FROM_PARTS + FROM_RESULTS and name not in drawing.names:  # (report.start_early's)
            drawing.add(name, log)
    t0 = time.perf_counter()

    def ready(key, part):  # each figure of a part queued as soon as its part is done
        log.add(**{key: part})
        for name in names:
            if name in FROM_PARTS and PART_OF[name] == key and name not in drawing.names:
                drawing.add(name, log)

    def rates_ready(key, part):  # Figure 7 from the goal rates, as soon as compute has them
        log.add(**{key: part})
        for name in names:
            if name in FROM_RESULTS and name not in drawing.names:
                drawing.add(name, log)

    parts = R.figure_parts(con, plan=log.plan(), ready=ready, learned=learned,
                           done=early.parts if early is not None else None)
    log.add(**parts)
    r = R.compute(con, parts=parts, ready=rates_ready)
    seconds = time.perf_counter() - t0
    log.results = r
    for name in names:
        if name in FROM_RESULTS and name not in drawing.names:  # compute had no goal rates to hand over
            drawing.add(name, log)
    return r, seconds
