"""The end of ``run-all``: install the analysis views, print the key tables, draw every figure
and write ``report.md`` and ``report.html`` (figures embedded). Reads only the log.
"""

from __future__ import annotations

import base64
import concurrent.futures as cf
import html
import importlib
import multiprocessing as mp
import threading
import time
import traceback
from pathlib import Path

import numpy as np
import pandas as pd

from psl_repro import atomic, crash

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
DIAGNOSTICS = ("diag_lost_matches", "diag_takeover")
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
FROM_PARTS = ("fig10_storage_room", "fig11_bed_elevator", "diag_lost_matches", "diag_takeover")
FROM_RESULTS = ("fig07_goal_rates",)  # its goal rates are the analysis' (paper_figures/fig07_goal_rates.py)
#: Slowest first, so that the last figures to start are short ones (about 0.4-1 s each on the paper profile).
DRAW_ORDER = ("fig10_storage_room", "fig05_laser_scans", "fig11_bed_elevator", "fig08_covert_failures",
              "fig06_context_signals", "diag_lost_matches", "diag_takeover", "fig04_environment", "fig09_execution_times",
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

    def __enter__(self):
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
        self.names.append(name)
        try:
            frames = importlib.import_module(f"paper_figures.{name}").frames(log)
        except Exception as exc:  # as a failed render: reported, not fatal
            if crash.disk_full(exc):
                raise
            traceback.print_exc()
            self.done[name] = (None, f"{type(exc).__name__}: {exc}".splitlines()[0])
            return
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


# ------------------------------------------------------------------ document blocks
class Doc:
    """Blocks rendered to both Markdown and HTML (no markdown library)."""

    def __init__(self):
        self.blocks: list[tuple] = []

    def h(self, level: int, text: str):
        self.blocks.append(("h", level, text))

    def p(self, text: str):
        self.blocks.append(("p", text))

    def ul(self, items):
        self.blocks.append(("ul", list(items)))

    def table(self, df: pd.DataFrame, index: bool = False):
        self.blocks.append(("table", df.reset_index() if index else df))

    def img(self, path: Path | None, caption: str, error: str = ""):
        self.blocks.append(("img", path, caption, error))

    def markdown(self, base: Path) -> str:
        out = []
        for b in self.blocks:
            if b[0] == "h":
                out.append("#" * b[1] + " " + b[2])
            elif b[0] == "p":
                out.append(b[1])
            elif b[0] == "ul":
                out.append("\n".join(f"- {x}" for x in b[1]))
            elif b[0] == "table":
                out.append(_md_table(b[1]))
            elif b[0] == "img":
                _, path, caption, error = b
                if path is None:
                    out.append(f"**{caption}** — not drawn: {error}")
                else:
                    out.append(f"![{caption}]({path.relative_to(base).as_posix() if path.is_relative_to(base) else path})\n\n*{caption}*")
        return "\n\n".join(out) + "\n"

    def html(self, title: str) -> str:
        e = html.escape
        out = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(title)}</title><style>"
               "body{font-family:sans-serif;max-width:1200px;margin:2em auto;line-height:1.4}"
               "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;padding:2px 8px;"
               "text-align:right}th{background:#eee}img{max-width:100%}figcaption{font-style:italic}"
               ".missing{color:#9b1c1c}</style></head><body>"]
        for b in self.blocks:
            if b[0] == "h":
                out.append(f"<h{b[1]}>{e(b[2])}</h{b[1]}>")
            elif b[0] == "p":
                out.append(f"<p>{_inline(b[1])}</p>")
            elif b[0] == "ul":
                out.append("<ul>" + "".join(f"<li>{_inline(x)}</li>" for x in b[1]) + "</ul>")
            elif b[0] == "table":
                df = b[1]
                head = "".join(f"<th>{e(str(c))}</th>" for c in df.columns)
                rows = "".join("<tr>" + "".join(f"<td>{e(_cell(v))}</td>" for v in r) + "</tr>"
                               for r in df.itertuples(index=False))
                out.append(f"<table><tr>{head}</tr>{rows}</table>")
            elif b[0] == "img":
                _, path, caption, error = b
                if path is None:
                    out.append(f"<p class='missing'><b>{e(caption)}</b> — not drawn: {e(error)}</p>")
                else:
                    data = base64.b64encode(path.read_bytes()).decode("ascii")
                    out.append(f"<figure><img alt='{e(caption)}' src='data:image/png;base64,{data}'>"
                               f"<figcaption>{e(caption)}</figcaption></figure>")
        out.append("</body></html>")
        return "\n".join(out)


def _cell(v) -> str:
    if isinstance(v, float):
        return "–" if pd.isna(v) else f"{v:.4g}"
    return "–" if v is None else str(v)


def _md_table(df: pd.DataFrame) -> str:
    cols = [str(c) for c in df.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for r in df.itertuples(index=False):
        lines.append("| " + " | ".join(_cell(v).replace("|", "/") for v in r) + " |")
    return "\n".join(lines)


def _inline(text: str) -> str:
    """Markdown **bold** and `code` to HTML, everything else escaped."""
    import re

    t = html.escape(text)
    t = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", t)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", t)


# ------------------------------------------------------------------ the report
# Each section is a function (doc, results, plan, figures, timing) -> None; build() runs them in
# SECTIONS order, so a new section is one function and one entry.
def section_title(d: Doc, r, plan, figures, timing) -> None:
    from analysis import paper, results as R, verdicts

    run = r.run
    d.h(1, f"psl_repro report: {run.get('run_id') or 'run'}")
    if r.claims:
        d.p(verdicts.one_seed_line(r))
    d.p("**Summary.**")
    d.ul(verdicts.summary_lines(r))
    d.p(f"Reproduction of {paper.CITATION}. Every number below is computed from the run's log "
        f"(`log.duckdb`); the paper's published numbers come from `analysis/paper.py`. Bootstrap intervals: "
        f"95 %, percentile method, {R.metrics.N_RESAMPLES} resamples, seed {r.seed}.")
    facts = [f"learner **{run.get('learner', 'psl')}**" + (" (the nearest-neighbour baseline, docs/baselines.md)"
                                                         if run.get("learner") == "knn" else "")]
    facts += as_run_facts(run.get("settings") or {}, (r.model or {}).get("params") or {})
    facts += [f"profile **{run.get('profile', '?')}**, seed {run.get('seed', '?')}, {len(r.trials)} trials "
             f"({', '.join(f'{m}: {n}' for m, n in r.trials.groupby('mode').size().items())}) on map '{plan.name}'"]
    if r.model:
        m = r.model
        roots = "" if m.get("n_roots") is None else f"{m['n_roots']} roots, "
        facts.append(f"model {m['model_id']}: **{m['n_hypotheses']} hypotheses** ({roots}mean length "
                     f"{m['mean_length']:.2f}, longest {m['max_length']}), {m['epochs']} epochs, trained in "
                     f"{m['train_seconds']:.1f} s")
    d.ul(facts)


#: Where the paper's text and the authors' code disagree (docs/psl.md, "Paper versus reference"):
#: setting -> (row, value the code ran, what it means, what the text has instead).
AS_RUN = {
    "overt_history": (4, "sensors", "laser only, as the authors' code ran it", "the text's event also holds the command"),
    "train_skip": (5, 20, "the first 20 targets of each demonstration skipped, as the authors' trainer",
                   "the text teaches every event"),
    "train_order": (6, "rounds", "one demonstration of every behaviour per round, as the authors' trainer",
                    "the text shuffles all 12"),
    "fallback": (7, "reference", "the authors' obstacle avoidance plus straight on", "the text describes none"),
    "parent_choice": (14, "last", "training extends the last qualifying hypothesis in the authors' match order",
                      "the text gives no rule"),
}
#: What a log written before a setting existed used.
AS_RUN_LEGACY = {"overt_history": "events", "train_skip": 0, "train_order": "shuffled", "fallback": "straight",
                 "parent_choice": "best"}


def as_run_facts(settings: dict, params: dict) -> list[str]:
    """One line per text-versus-code choice of the run (rows 4-7 and 14 of docs/psl.md's table)."""
    values = {**AS_RUN_LEGACY, **{k: v for k, v in {**params, **settings}.items() if k in AS_RUN}}
    lines = []
    for key, (row, code, means, text) in AS_RUN.items():
        v = values[key]
        side = "the authors' code" if v == code else "not the authors' code"
        lines.append(f"{key} **{v}** ({side}; docs/psl.md, Paper versus reference, row {row}: "
                     + (f"{means}; {text})" if v == code else f"the code ran {code!r}: {means})"))
    return lines


def section_claims(d: Doc, r, plan, figures, timing) -> None:
    from analysis import results as R, verdicts as V

    d.h(2, "Claims of Sections 7, 7.1 and 8")
    if not r.claims:
        d.p("**Not available:** the log holds no trials.")
        return
    d.p("One row per quantitative claim of the paper's Sections 5, 7, 7.1 and 8; the paper's values come from "
        "`analysis/paper.py`, ours from this log. Each verdict follows the rule of its kind in `analysis/verdicts.py`, "
        f"named in the last columns: **{V.REPRODUCES}**, **{V.PARTLY}** (a claim of parts, some of which hold), "
        f"**{V.NOT_SHOWN}** (the data decide neither way), **{V.DOES_NOT}** or **{V.NOT_MEASURABLE}**. "
        + " ".join(f"**{k.capitalize()}**: {t}." for k, t in V.RULE_TEXT.items() if k != "pattern")
        + " A claim of the paper's text (every condition, every behaviour, the two largest differences) is judged "
        "by its own rule, named in its row. Times are the time to goal (the correct goal first reached, overt by the "
        "true path, covert by the imagined place) in the correct runs, for both modes; durations, which our end rules "
        "set, are a second, labelled line. **Counted** rows are independent facts; **derived** rows recombine the "
        "same tables (H1 and Section 8 read the splits' trials) and **alternative** rows judge a counted claim "
        "another way (another covert judgement, the goal context's δ): both are shown and never counted. The "
        f"share margin ±{100 * V.SHARE_MARGIN:.0f} points is ours (the paper's 180 runs alone give about ±7 for "
        f"65 %); the verdicts at ±{100 * V.SHARE_MARGINS[0]:.0f} and ±{100 * V.SHARE_MARGINS[-1]:.0f} are in the summary. "
        "Intervals: 95 % bootstrap (the paper's side a binomial draw of its 180 runs); their generators come from "
        "`psl_repro/seeding.py`.")
    d.table(R.claims_table(r))


def section_hypotheses(d: Doc, r, plan, figures, timing) -> None:
    from analysis import paper, verdicts

    d.h(2, "The paper's hypotheses (Section 6)")
    items = []
    for name, verdict, why in verdicts.hypotheses(r):
        items.append(f"**{name}** — {paper.HYPOTHESES[name]} Paper (Section 7): {paper.FINDINGS[name]}. "
                     f"**This run: {verdict}.** {why[:1].upper() + why[1:]}.")
    d.ul(items)


def section_goal_rates(d: Doc, r, plan, figures, timing) -> None:
    from analysis import results as R, verdicts

    d.h(2, "Goal-reach rates")
    d.p("Three judgements of a covert run, each seeing the whole simulation (a covert trial ends when the "
        "simulation comes to rest, when nothing matches, or at the step limit): the **dead-reckoned path** (the "
        "predicted commands integrated from the start pose) entering a goal circle; the **imagined place** (for "
        "each step, the demonstration pose where the drawn hypothesis's percept was recorded) entering a goal "
        "circle; and the **sensory classifier** (the percepts dwelling on those a demonstration recorded in a "
        "goal circle). Overt runs are judged by their true path; their other two columns validate the "
        "judgements where the pose is known.")
    d.table(R.rates_table(r))
    d.h(3, "Covert runs: the three judgements against the paper")
    d.table(R.covert_rates_table(r))
    d.p(f"Closest to the paper's method: the **{R.JUDGEMENT_LABELS[verdicts.CLOSEST_METHOD]}**, because "
        f"{verdicts.CLOSEST_METHOD_WHY}.")
    cov = r.trials[r.trials["mode"] == "covert"]
    if len(cov):
        same = int((cov["place_goal"].fillna("") == cov["sensory_goal"].fillna("")).sum())
        d.p(f"The imagined place and the sensory classifier name the same goal (or none) in {same} of {len(cov)} covert "
            "runs. They nearly agree by construction: a place inside a goal circle means the percept is one that a "
            "demonstration recorded there, which is what the classifier looks for (it also asks for 5 steps in a row).")
    d.h(3, "Per condition (overt: true path; covert: imagined place)")
    d.table(R.condition_table(r, judgement=verdicts.CLOSEST_METHOD))
    d.h(3, "Demonstrated against novel conditions (correct goal)")
    d.table(timing["_novelty"] if "_novelty" in timing else verdicts.novelty_rates(r, plan))


def section_times(d: Doc, r, plan, figures, timing) -> None:
    from analysis import paper, results as R

    d.h(2, "Execution times: overt against covert")
    d.p(f"Two-tailed two-sample t-tests, overt against covert. The first row is the paper's sample (Section 7.1: "
        f"\"over all runs\", p < {paper.TIME_TEST_P_BELOW}): the duration of every run, which needs no judgement of "
        "the goal. The other rows are ours: the time at which a goal was first reached, covert by each judgement, over "
        "the runs that reached a goal and over the correct-goal runs only. **Student's** test assumes equal variances "
        "(pooled); **Welch's** does not. The direction column gives the sign of each effect. Per condition: Figure 9.")
    d.table(R.time_table(r))


def section_agreement(d: Doc, r, plan, figures, timing) -> None:
    from analysis import results as R

    d.h(2, "Classifier agreement")
    d.p("How often the path-based goal equals the sensory classifier's goal (runs where neither finds a goal agree).")
    d.table(R.agreement_table(r))
    for mode in ("overt", "covert"):
        d.p(f"{mode}: path-based outcome (rows) against sensory outcome (columns)")
        d.table(r.crosstabs[mode], index=True)


def section_places(d: Doc, r, plan, figures, timing) -> None:
    from analysis import distortions, results as R

    d.h(2, "Distortions seen in the imagined-place track (Section 7.1)")
    pl = r.places
    if not pl.get("available"):
        d.p(f"**Not available:** {pl.get('note')}.")
        return
    d.p(f"Per run, the imagined place is followed along the goal behaviour's route (remaining route length, from "
        f"the demonstration step of each place). A **jump** is a place move of more than {distortions.JUMP_M:g} m in "
        f"one step (the robot moves at most 0.03 m); a **back-jump** lengthens the remaining route (the oscillating "
        f"percepts the paper blames for Figure 10's prolonged simulation), a **forward jump** shortens it (the "
        f"shape Figure 11's lost segment would take, though jumps are counted in overt runs too). The paper argues that many matching hypotheses drive the oscillation: the table "
        f"compares n_matching at back-jumps with the other steps, and the rank correlation (Spearman) over runs of "
        f"back-jumps per second with mean n_matching. The **gap** is the distance between the pose (true overt, "
        f"dead-reckoned covert) and the imagined place; the tracks **part ways** when it stays above "
        f"{distortions.PART_M:g} m for {distortions.PART_DWELL} steps.")
    d.table(R.places_table(r))


def section_storage(d: Doc, r, plan, figures, timing) -> None:
    from analysis import results as R

    d.h(2, "Storage-room distortion (Section 7.1, Figure 10)")
    s = r.storage
    if s.get("available"):
        d.p(f"Runs of {s['condition']} (the paper's subset); room polygon from {s['rooms_source']}. Prediction error δ "
            "of the most confident context (largest γ) at each step, in the room against the rest of the path. Two "
            "two-tailed tests: paired t-test over runs of each run's mean δ (runs with steps on both sides), and "
            "Welch's t-test over all steps (steps are autocorrelated, so its p is optimistic). Exit: first step "
            "outside the room (overt by the true pose, covert by the dead-reckoned one, as the paper's Figure 5B); "
            "exit times are summarised by their median with a bootstrap interval, here and in Figure 10.")
        d.table(R.storage_table(r))
        d.p("The paper's own δ comparison (Section 7.1): δ of overt against covert runs over their room periods, "
            "each run's mean over the paper's window (p = 0.24 in the paper, no difference); the test is in the claims "
            "table.")
        d.table(timing["_windows"] if "_windows" in timing else R.window_table(r))
        d.p("What the percepts do at the start (medians over runs): the number of matching hypotheses over the first "
            "seconds and while the pose is in the room (the paper: \"a relatively large number\" until the exit, "
            "Figure 10C, D), how much of the first steps the imagined place spends in the room, when it is last there, "
            "and how often it jumps (the paper's \"oscillating perceptions\", Section 7.1).")
        d.table(R.percepts_table(r))
        d.p("Matching hypotheses over time, mean per second over the runs (Figure 10C, D; the paper: a long initial "
            "period of many matches covertly, a short one overtly):")
        d.table(R.matching_table(r))
        d.p("With δ of the goal context instead (it never saw the storage room, so its δ there is near 1):")
        d.table(R.storage_table(r, "tests_goal_context"))
        d.p("Our addition, over every run starting in the storage room (all three goals; not the paper's subset, so "
            "no paper p beside it):")
        d.table(R.storage_table(r, "tests_all_starts"))
    else:
        d.p(f"**Not available:** {s.get('note')}.")


def section_abbreviation(d: Doc, r, plan, figures, timing) -> None:
    from analysis import distortions, results as R

    d.h(2, "Bed → elevator abbreviation (Figure 11)")
    a = r.abbreviation
    if a.get("available"):
        d.p(f"Similarity measure: PSL's event membership over the 20 sectors with width ε = {distortions.WIDTH} m. "
            f"Elevator-approach resemblance: best membership to the percepts the {a['behavior']} demonstrations recorded "
            f"on their last {distortions.APPROACH_M:g} m before the goal (onset: ≥ {distortions.THRESHOLD} for "
            f"{distortions.DWELL} steps). Percept localisation: each percept is placed where the demonstrations recorded "
            f"the percept it resembles most; a skip is a jump of more than {distortions.SKIP_M:g} m forward along the "
            f"{a['behavior']} route that lasts {distortions.DWELL} steps. The skipped segment begins where the percepts "
            "were localised just before the jump.")
        d.ul(R.abbreviation_lines(r))
    else:
        d.p(f"**Not available:** {a.get('note')}.")


def section_model_and_run(d: Doc, r, plan, figures, timing) -> None:
    from analysis import results as R

    d.h(2, "Model and run")
    run = r.run
    if r.model:
        m = r.model
        d.p("Hypotheses per context (a hypothesis can belong to several contexts): " +
            ", ".join(f"{k}: {v}" for k, v in m["hypotheses_per_context"].items()) + ".")
        d.p("Hypothesis lengths: " + ", ".join(f"{k}: {v}" for k, v in m["length_histogram"].items()) + ".")
        curve = m["training_curve"].rename(columns={"correct_fraction": "correct fraction", "n_hypotheses": "hypotheses"})
        d.table(curve)
    d.p("Run time: " + "; ".join(run_time_parts(run, timing)) + ".")
    d.table(r.control.assign(fallback_share=r.control["fallback_share"].map(R.pct)) if len(r.control) else r.control)


def run_time_parts(run: dict, timing: dict) -> list[str]:
    """The run-time line: logged phases (wall clock), the trials' summed worker time, and the
    report's own steps; each label once."""
    labels = {"run": "whole run", "trials": "trials (wall clock)"}
    parts = [f"{labels.get(k[: -len('_seconds')], k[: -len('_seconds')])}: {v:.1f} s" for k, v in run.items()
             if k.endswith("_seconds") and k != "trial_wall_seconds" and pd.notna(v)]
    parts.append(f"{run.get('n_trials', 0)} trials, {run.get('trial_steps', 0) or 0} steps, "
                 f"{(run.get('trial_wall_seconds') or 0):.1f} s of worker time")
    parts += [f"{k}: {v:.1f} s" for k, v in timing.items() if v is not None and not k.startswith("_")]
    return parts


def section_differences(d: Doc, r, plan, figures, timing) -> None:
    from analysis import verdicts

    d.h(2, "Differences from the paper")
    d.ul(verdicts.differences(r))


def section_control(d: Doc, r, plan, figures, timing) -> None:
    from analysis.results import pct
    from psl_repro.verification import required

    d.h(2, "Overt control")
    v = r.verifications
    if len(v):
        bad = v[~v["passed"]]
        runs = int(v["runs"].iloc[0])
        d.p("**The paper's demonstration check** (Section 5): PSL trained on one behaviour's demonstrations alone "
            f"drives that behaviour's own condition ({int(v['runs'].iloc[0])} overt runs each, {int(v['epochs'].iloc[0])} "
            f"epochs). A behaviour passes with at least {required(runs)} of {runs} correct. "
            + ("All behaviours pass." if not len(bad) else
               f"**Warning: {', '.join(f'{b} {c}/{n}' for b, c, n in bad[['behavior', 'correct', 'runs']].itertuples(index=False))} "
               f"below {required(runs)} of {runs}** (the paper: all passed); docs/world.md gives the measured causes."))
        t = v.assign(correct=v["correct"].astype(str) + " / " + v["runs"].astype(str),
                     fallback_share=v["fallback_share"].map(pct),
                     collisions=v["collisions"].astype(str) + " / " + v["runs"].astype(str),
                     passed=v["passed"].map({True: "pass", False: "FAIL"}))
        d.table(t[["behavior", "correct", "fallback_share", "collisions", "passed"]].rename(
            columns={"fallback_share": "fallback steps", "collisions": "runs touching a wall"}))
    else:
        d.p("The demonstration check (Section 5) was not run for this log (quick profile or --no-verify).")
    c = r.control_conditions
    if len(c):
        d.p("**Per condition** (overt): the share of steps the fallback drove (no hypothesis matched), runs that "
            "touched a wall or furniture, runs that lost their match at least once, and where they first lost it "
            "(median place, commonest room), and how far the imagined place lagged behind the robot there (median, m).")
        t = c.assign(correct=c["correct"].map(pct), fallback_share=c["fallback_share"].map(pct),
                     first_loss=[("–" if np.isnan(x) else f"({x:.1f}, {y:.1f})") for x, y in
                                 zip(c["first_loss_x"], c["first_loss_y"])])
        cols = ["condition", "runs", "correct", "fallback_share", "runs_with_collisions", "runs_losing_match", "first_loss"]
        if "place_lag_m" in t:
            t["place_lag_m"] = t["place_lag_m"].map(lambda v: "–" if np.isnan(v) else f"{v:.2f}")
            cols.append("place_lag_m")
        if "first_loss_room" in t:
            t["first_loss_room"] = t["first_loss_room"].fillna("–")
            cols.append("first_loss_room")
        d.table(t[cols])
    lo = r.losses
    if len(lo):
        d.p(f"**First losses** ({len(lo)} overt runs): the nearest demonstrated event misses on a median "
            f"{lo['n_missed'].median():.0f} dimension(s), by a median {100 * lo['worst_excess'].median():.0f} % beyond "
            f"the membership width; a motor dimension is among them in {100 * lo['motor_missed'].mean():.0f} % of "
            "the losses. A miss on the laser sectors alone means the robot saw the place from a pose no "
            "demonstration took (docs/world.md).")
        if "place_lag_m" in lo and lo["place_lag_m"].notna().any():
            lag, hd = lo["place_lag_m"].dropna(), lo["heading_lag_deg"].dropna()
            d.p(f"**Where PSL thought the robot was** just before the loss: the imagined place of the last step "
                f"PSL drove lies a median {lag.median():.2f} m from the robot (90th percentile {lag.quantile(0.9):.2f} m), "
                f"and that demonstration step's heading differs from the robot's by a median "
                f"{hd.abs().median():.0f}° ({len(lag)} losses). A lag at a turn means the robot kept replaying the "
                "part of the route before it and turned late (docs/world.md).")
    path, err = figures.get("diag_lost_matches", (None, "not drawn"))
    d.img(path, CAPTIONS["diag_lost_matches"], err)


def section_takeover(d: Doc, r, plan, figures, timing) -> None:
    """Why overt runs of the demonstrated conditions miss their goal (analysis/takeover.py)."""
    from analysis import takeover as T
    from analysis.text import pct

    diag = getattr(r, "takeover", None) or {}
    d.h(2, "The take-over of demonstrated routes")
    if not diag.get("available"):
        d.p(f"Not diagnosed: {diag.get('why') or 'no diagnosis in the results'}.")
        return
    d.p(f"Each lost overt run of a demonstrated condition (start → goal of a behaviour, every context trained, "
        f"λ as logged) is read step by step. Its course *turns away* from the route at the first step from which "
        f"it stays over {T.OFF_ROUTE_M} m from every demonstrated pose of the behaviour for "
        f"{T.OFF_ROUTE_STEPS * 0.05:.0f} s. A hypothesis's *origin* is the behaviour whose demonstration recorded its "
        f"target: a target of another origin drives the robot as that demonstration drove. In the "
        f"{T.WINDOW_STEPS * 0.05:.0f} s before the turn-away the log gives the drawn origins; the matching set and "
        "the powers of each draw are recomputed from the model and the logged events through the engine's own rules "
        "(the runner's history, `PSL.powers`: eq. 8 under the logged λ), and checked against the logged number of "
        "matches at every step. A run is *taken over* when at least half of those draws were of another origin; its "
        "take-over *began* at the start of the last stretch of mostly other-origin draws (over 1 s).")
    if not diag.get("model"):
        d.p("The model file of this log is missing, so the powers were not recomputed.")
    t = T.behaviour_table(diag)
    if len(t):
        show = t.copy()
        for c in ("drawn other origins (2 s before)", "other origins' power share", "other drawn, no route candidate",
                  "others' power via the route's record"):
            show[c] = show[c].map(pct)
        for c in ("take-over began (m along)", "turned away (m along)"):
            show[c] = show[c].map(lambda v: "–" if pd.isna(v) else f"{v:.1f}")
        d.table(show)
        mism = int(diag["runs"].get("recompute_mismatches", pd.Series(dtype=float)).fillna(0).sum())
        d.p(f"Recomputation: {mism} step(s) where the recomputed matching set differs from the log's "
            "(number of matches or the drawn hypothesis).")
    else:
        d.p("No overt run of a demonstrated condition was lost.")
    for b, route in diag.get("routes", {}).items():
        st = T.shared_stretch(route)
        if st is not None and len(t) and b in set(t["behaviour"]):
            d.p(f"**{b}, driven exactly along its first demonstration**: the other origins hold at least 20 % of the "
                f"draw's power from {st[0]:.1f} to {st[1]:.1f} m along the route (at most {pct(st[2])}); there the "
                "route's views are shared with the other behaviours' routes.")
    said = T.statement(diag)
    if said:
        d.p(said)
    notes = diag.get("check_notes", {})
    ch = diag.get("check")
    if notes:
        d.p("**The demonstration check's failed runs** (PSL trained on the behaviour alone, no other origin exists), "
            "rerun from the log's seed: " + "; ".join(f"{b}: {n}" for b, n in notes.items()) + ".")
    c = T.control_table(diag)
    if len(c):
        d.p("**Lost on the route, not taken over**: the lost overt runs of another verdict beside the check's "
            "failed runs. Where both turn away and end at the same places, the control fails there on the "
            "behaviour's own hypotheses (docs/world.md), whatever the other contexts do.")
        d.table(c.assign(**{"turned away (m along)": c["turned away (m along)"].map(lambda v: f"{v:.1f}"),
                            "fallback (2 s before)": c["fallback (2 s before)"].map(pct)}))
    path, err = figures.get("diag_takeover", (None, "not drawn"))
    d.img(path, CAPTIONS["diag_takeover"], err)


def captions(r) -> dict[str, str]:
    """The captions, with how typical each example is, computed from the log (issue 17, items 6 and 8)."""
    from paper_figures import common
    from paper_figures.fig05_laser_scans import CONDITION

    out = dict(CAPTIONS)
    if r.has_trials:
        parts = []
        for mode in ("overt", "covert"):
            row, how, k, n = common.typical(r.trials, CONDITION, mode)
            if row is not None:
                parts.append(f"{mode} trial {row['trial_id']}: {how}")
        g = r.trials[(r.trials["condition"] == CONDITION) & (r.trials["mode"] == "covert")]
        if len(g):
            parts.append(f"the dead-reckoned path reaches the kitchen in {int((g['outcome'] == 'correct').sum())} of "
                         f"{len(g)} covert runs")
        out["fig05_laser_scans"] += " Here: " + "; ".join(parts) + "."
    a = r.abbreviation
    if a.get("available"):
        runs = a["runs"]
        k = {m: (int(runs.loc[runs["mode"] == m, "skip_s"].notna().sum()), int((runs["mode"] == m).sum()))
             for m in ("overt", "covert")}
        out["fig11_bed_elevator"] += (f" The same detector finds a jump in {k['covert'][0]} of {k['covert'][1]} covert "
                                      f"and {k['overt'][0]} of {k['overt'][1]} overt runs, so a jump alone is not the "
                                      "paper's lost segment (claims table).")
    return out


def explore_links(r) -> dict[str, list[str]]:
    """Explorer URLs (docs/explore.md) of the trials a figure shows, chosen by the figure's own rule:
    Figure 5's overt and covert examples side by side, Figure 11's covert example beside its
    overt partner. Start the viewer with ``python -m psl_repro explore --db log.duckdb``."""
    from paper_figures import fig05_laser_scans as f5, fig11_bed_elevator as f11
    from psl_repro.explore.links import view_url

    out: dict[str, list[str]] = {}
    t = r.trials
    if t is None or not len(t):
        return out
    overt, _ = f5.choose(t, "overt")
    covert, _ = f5.choose(t, "covert")
    if overt is not None and covert is not None:
        out["fig05_laser_scans"] = [f"overt trial {int(overt['trial_id'])} beside covert trial {int(covert['trial_id'])}: "
                                    f"{view_url(int(overt['trial_id']), compare=int(covert['trial_id']))}"]
    ab = r.abbreviation or {}
    runs = ab.get("runs") if isinstance(ab, dict) and ab.get("available") else None
    ex = f11.example(runs) if runs is not None and len(runs) else None
    if ex is not None:
        tid = int(ex["trial_id"])
        row = t[t["trial_id"] == tid]
        partner = overt_partner(t, row.iloc[0]) if len(row) else None
        other = None if partner is None else int(partner["trial_id"])
        said = lambda r: f" ({r['outcome']})" if "outcome" in r else ""  # noqa: E731
        out["fig11_bed_elevator"] = [f"covert trial {tid}{said(row.iloc[0]) if len(row) else ''}"
                                     + (f" beside overt trial {other}{said(partner)}" if other is not None else "")
                                     + f": {view_url(tid, compare=other)}"]
    return out


def overt_partner(trials, covert):
    """The overt run to compare a covert run with: one of its condition that reached the goal
    (the route the covert run should have imagined), its own repetition's when that one did,
    else the nearest repetition's; any overt run of the condition when none reached it."""
    same = trials[(trials["mode"] == "overt") & (trials["condition"] == covert["condition"])]
    if not len(same):
        return None
    good = same[same["outcome"] == "correct"] if "outcome" in same else same
    pool = good if len(good) else same
    order = (pool["repetition"] - int(covert["repetition"])).abs()
    return pool.assign(_d=order).sort_values(["_d", "trial_id"]).iloc[0]


def section_lambda(d: Doc, r, plan, figures, timing) -> None:
    """λ modes without a goal (docs/recognition.md): where the robot goes from each start."""
    from analysis import recognition as AR

    t = r.trials
    modes = AR.lambda_modes(t)
    d.h(2, f"λ mode {', '.join(modes)}: where the robot goes from each start")
    d.p("No context is the goal: under **all** every context has λ = 1.0 throughout (the reference's "
        "`setAllActive`); under **recognition** every context starts at 1.0 and from the second step on λ_t = γ_t "
        "(eq. 15, the reference's `Responsibility.propagateToLibrary`). A run's outcome is the goal it reached "
        "first (or none) under each judgement; `outcome` reads `reached` or `failed`. Shares of the runs from "
        "each start, with 95 % bootstrap intervals.")
    d.table(AR.destinations(t, plan.goal_areas, seed=r.seed))
    d.h(3, "Reaching some goal")
    d.table(AR.reached_shares(t, seed=r.seed))
    own = timing.get("_own")
    if own is not None and len(own):
        k, n = int(own["reached its goal"].sum()), int(own["runs"].sum())
        pairs = ", ".join(f"{b.start} → {b.goal}" for b in plan.behaviors)
        d.h(3, "Does the start pick its own behaviour's goal?")
        d.p(f"The goal of the behaviour demonstrated from each start ({pairs}) was reached in **{k} of {n}** runs "
            f"(overt by the path, covert by the imagined place). Why, from the log: the share of steps driven by "
            f"hypotheses from that behaviour's demonstrations (their provenance), in the first {AR.EARLY_S:g} s and "
            "after.")
        d.table(own)
    sett = timing.get("_settling")
    if sett is not None and len(sett):
        x = t.merge(sett, on="trial_id")
        rows = []
        for (lam, mode), g in x.groupby(["lambda_mode", "mode"], sort=False):
            ok = g["settle_s"].notna()
            rows.append({"λ mode": lam, "mode": mode, "runs": len(g), "settled": int(ok.sum()),
                         "settled after (s, median)": round(float(g.loc[ok, "settle_s"].median()), 2) if ok.any() else None,
                         "share of the run (median)": R_pct(float((g.loc[ok, "settle_s"] / (0.05 * g.loc[ok, "n_steps_x"])).median()))
                         if ok.any() else "–",
                         "final context": ", ".join(f"{k}: {v}" for k, v in g["final_context"].fillna("tie").value_counts().items())})
        d.p("How fast γ settles: the time from which the most confident context stays the one the run ends on "
            "(settled: the run ends with one context on top).")
        d.table(pd.DataFrame(rows))


def R_pct(x: float) -> str:
    return "–" if x != x else f"{100 * x:.0f} %"


def section_recognition(d: Doc, r, plan, figures, timing) -> None:
    """recognize's results (docs/recognition.md), when the log holds them."""
    rec = timing.get("_recognition")
    if rec is None:
        return
    from analysis import recognition as AR

    runs, st = rec
    d.h(2, "Recognising a behaviour while it is shown")
    d.p("Each demonstration is held out, a model is trained on the others and the held-out events are fed in order; "
        "γ (eq. 15) follows each context's prediction error. **Final accuracy**: the largest γ at the end is the "
        "true behaviour's; **steps right**: the share of steps where it is; **time to recognition**: the first step "
        "from which it stays right, as a share of the demonstration (never: 100 %); **right at 10 % / 25 %**: the "
        "largest γ is the true behaviour's at that share of the stream (early recognition: the final guess is nearly "
        "free, since the three behaviours start in different rooms). A tie names no behaviour. Targets (issue 21): "
        "final accuracy ≥ 11 of 12, median time to recognition ≤ 40 %. The σ marked best is chosen on the held-out "
        "results themselves, so its numbers are optimistic; `recognize --nested` chooses σ per held-out "
        "demonstration by an inner leave-one-out over the other eleven, and the targets are judged there.")
    tab = AR.sigma_table(runs, st)
    early = timing.get("_recognition_early")
    if early is not None and len(early):
        tab = tab.merge(early, on=["learner", "σ"], how="left")
    show = tab.assign(**{"final accuracy": tab["final accuracy"].map(R_pct), "steps right": tab["steps right"].map(R_pct),
                         "median time to recognition": tab["median time to recognition"].map(R_pct)})
    d.table(show)
    for _, run in runs.iterrows():
        best = float(run["best_sigma"])
        b = tab[(tab["learner"] == run["learner"]) & tab["best"]]
        nest = AR.nested_of(run)
        if nest:
            n = nest["n"]
            ok = nest["final_right"] >= n - 1 and nest["median_recognition_fraction"] <= 0.4
            d.p(f"**{run['learner']}, nested σ** (no test-set selection): the inner leave-one-out chose "
                + ", ".join(f"σ = {float(k):g} in {v} of {n} folds" for k, v in sorted(nest["sigma_counts"].items(),
                                                                                     key=lambda kv: float(kv[0])))
                + f"; at each fold's own σ, {nest['final_right']} of {n} recognised at the end, median time to "
                  f"recognition {R_pct(nest['median_recognition_fraction'])}, right at "
                + ", ".join(f"{float(f):.0%}: {k} of {n}" for f, k in nest["right_at"].items())
                + f": accuracy and recognition targets **{'met' if ok else 'missed'}** at the nested σ.")
        elif len(b):
            d.p(f"**{run['learner']}**: σ chosen on the held-out results (no `--nested` run in this log), so the "
                "targets below are judged on the test set.")
        if len(b):
            b = b.iloc[0]
            ok = b["final right"] >= b["streams"] - 1 and b["median time to recognition"] <= 0.4
            d.p(f"**{run['learner']}** (`{run['recognition_id']}`, {run['seconds']:.0f} s): at the σ best on the held-out results, {best:g}, "
                f"{b['final right']} of {b['streams']} held-out demonstrations recognised at the end, median time to "
                f"recognition {R_pct(b['median time to recognition'])} of the demonstration "
                f"({b['median time to recognition (s)']:.1f} s): accuracy and recognition targets "
                f"**{'met' if ok else 'missed'}**; the whole recognize took {run['seconds']:.0f} s (target ≤ 180 s on 2 "
                "cores; `train_seconds` in `recognitions`).")
        d.p(f"Confusion at σ = {best:g} ({run['learner']}), true behaviour (rows) against the final guess:")
        d.table(AR.confusion_table(st, run["recognition_id"], best), index=True)
        nov = AR.sigma_table(runs[runs["recognition_id"] == run["recognition_id"]], st, kind="novel_overt")
        if len(nov):
            n = nov[np.isclose(nov["σ"], best)].iloc[0]
            d.p(f"Overt runs of the novel conditions ({n['streams']} runs, a model on all demonstrations, scored "
                f"against the goal's context that drove them): final {n['final right']} of {n['streams']}, "
                f"{R_pct(n['steps right'])} of steps; these routes recombine parts of two behaviours, so a switch of "
                "the largest γ along the way is expected, not an error.")
            d.table(AR.confusion_table(st, run["recognition_id"], best, kind="novel_overt"), index=True)
        tele = AR.sigma_table(runs[runs["recognition_id"] == run["recognition_id"]], st, kind="novel_teleop")
        if len(tele):
            n = tele[np.isclose(tele["σ"], best)].iloc[0]
            d.p(f"The teleoperator's drives along the novel routes ({n['streams']} drives, one per route, the model on "
                f"all demonstrations, scored against the context of the behaviour ending at the route's goal): final "
                f"{n['final right']} of {n['streams']}, {R_pct(n['steps right'])} of steps, median time to recognition "
                f"{R_pct(n['median time to recognition'])} ({n['median time to recognition (s)']:.1f} s); per route "
                f"at σ = {best:g} (never recognised: –):")
            per = AR.route_table(st, run["recognition_id"], best)
            d.table(per.assign(**{"steps right": per["steps right"].map(R_pct),
                                  "time to recognition": per["time to recognition"].map(R_pct),
                                  "time to recognition (s)": per["time to recognition (s)"].map(
                                      lambda v: "–" if v != v else f"{v:.2f}"),
                                  "final right": per["final right"].map({True: "yes", False: "no"})}))


def section_goalless_title(d: Doc, r, plan, figures, timing) -> None:
    from analysis import recognition as AR

    run = r.run
    d.h(1, f"psl_repro report: {run.get('run_id') or 'run'}")
    d.p(f"λ mode **{', '.join(AR.lambda_modes(r.trials))}** (docs/recognition.md): no context is the goal, so the "
        "paper's claims, goal rates and distortions (which judge a goal) do not apply; this report shows where the "
        "robot goes from each start. Every number is computed from the run's log (`log.duckdb`).")
    facts = [f"learner **{run.get('learner', 'psl')}**"]
    facts += as_run_facts(run.get("settings") or {}, (r.model or {}).get("params") or {})
    facts += [f"profile **{run.get('profile', '?')}**, seed {run.get('seed', '?')}, {len(r.trials)} trials "
              f"({', '.join(f'{m}: {n}' for m, n in r.trials.groupby('mode').size().items())}) on map '{plan.name}'"]
    d.ul(facts)


def section_some_figures(d: Doc, r, plan, figures, timing) -> None:
    """The figures drawn that Figures 4-11's section does not show (goal-free logs, recognition)."""
    names = [n for n in figures if n not in FIGURES + DIAGNOSTICS or timing.get("_goalless")]
    names = [n for n in names if n not in DIAGNOSTICS]
    if not names:
        return
    d.h(2, "Figures" if timing.get("_goalless") else "Recognition figures")
    for name in names:
        path, err = figures.get(name, (None, "not drawn"))
        d.img(path, CAPTIONS[name], err)


def section_figures(d: Doc, r, plan, figures, timing) -> None:
    d.h(2, "Figures")
    caps = captions(r)
    try:
        links = explore_links(r)
    except Exception as exc:  # a link is a convenience: it must not lose the report
        links = {}
        print(f"report: explorer links not made ({type(exc).__name__}: {exc})")
    for name in FIGURES:
        path, err = figures.get(name, (None, "not drawn"))
        d.img(path, caps[name], err)
        if links.get(name):
            d.p("Explore these runs step by step (`python -m psl_repro explore --db log.duckdb`, then open): "
                + "; ".join(links[name]))


def section_reenactment(d: Doc, r, plan, figures, timing) -> None:
    """Can this learner reenact a route covertly? The comparison's row of this run (issue 31;
    analysis/reenactment.py), computed in ``_extras`` (``_reenactment``) for a gru run only."""
    row = timing.get("_reenactment")
    if row is None:
        return
    from analysis import reenactment

    d.h(2, "Covert reenactment (one instrument for every learner)")
    d.p("A generated percept has no recorded source, so this run's imagined place (`place_x`, `place_y`) is the "
        "**sensory place estimate**: the pose of the demonstration step whose recorded percept the predicted one "
        "resembles most (the sensory classifier's membership; `models.summary_json` says `\"place_estimate\": "
        "\"sensory\"`). Covert runs judged by the dead-reckoned path, by that place, and as a **coherent "
        f"reenactment** (correct by the place, and no move of it over {reenactment.COHERENT_JUMP_M:g} m in one step "
        "before the goal); the share of the first 10 places in the start room; jumps (moves over 0.5 m) per run; "
        "the share of the covert percepts that resemble a recorded one (membership ≥ 0.6); "
        "the storage → TV runs' exit from the storage room (medians; Figure 10). docs/baselines.md compares PSL, "
        "kNN and the GRU at seeds 0-2 by the same measures.")
    d.table(reenactment.table([row]))


def section_coherence(d: Doc, r, plan, figures, timing) -> None:
    from analysis import coherence  # issue 37 (docs/coherence.md); computed in _extras

    coherence.section(d, r, plan, figures, timing)


SECTIONS = [section_title, section_claims, section_hypotheses, section_goal_rates, section_times, section_agreement, section_places,
            section_storage, section_abbreviation, section_control, section_takeover, section_differences, section_model_and_run,
            section_figures, section_recognition, section_some_figures, section_reenactment, section_coherence]
#: a log of λ mode all or recognition (docs/recognition.md)
GOALLESS_SECTIONS = [section_goalless_title, section_lambda, section_recognition, section_model_and_run,
                     section_some_figures]


def build(r, plan, figures: dict, timing: dict, sections=None, extras: dict | None = None) -> Doc:
    """``extras``: what the λ-mode and recognition sections read besides ``r`` (``_extras``),
    passed to them among the timings under keys starting with ``_`` (never printed)."""
    d = Doc()
    extras = extras or {}
    t = {**timing, **extras}
    for section in sections or (GOALLESS_SECTIONS if extras.get("_goalless") else SECTIONS):
        section(d, r, plan, figures, t)
    return d


def _extras(con, r, plan=None) -> dict:
    """The log's recognize results and, for a log without goals, how fast γ settles (docs/recognition.md);
    with the ``plan``, the goal sections' two slowest tables (bootstraps), computed while the figures
    are still being drawn (docs/performance.md, Report)."""
    from analysis import recognition as AR

    out: dict = {}
    if plan is not None and r.has_trials and not AR.goalless(r.trials):
        from analysis import results as R, verdicts

        out["_novelty"] = verdicts.novelty_rates(r, plan)
        from analysis import coherence

        out["_coherence"] = coherence.compute(con, plan)
        out["_windows"] = R.window_table(r)
    if AR.goalless(r.trials):
        out["_goalless"] = True
        sig = con.execute("SELECT trial_id, step, context, gamma FROM context_signals").df()
        out["_settling"] = AR.settling(sig)
        from analysis import data

        out["_own"] = AR.own_behaviour(con, data.plan_from_log(con))
    runs = AR.latest(con)
    if len(runs):
        out["_recognition"] = (runs, AR.streams(con, runs["recognition_id"]))
        out["_recognition_early"] = AR.early_table(con, runs)
    if plan is not None and r.has_trials and r.run.get("learner") == "gru":
        from analysis import reenactment

        out["_reenactment"] = reenactment.summary(con, plan)
    return out


def section_ratings(d: Doc, con, r) -> None:
    """The covert runs rated by eye (``explore --rate``, docs/explore.md "Rating"), when the log's
    side file holds any: each rater's outcome split beside the paper's, and Cohen's κ."""
    from analysis import ratings as AR

    got = con.execute("SELECT path FROM duckdb_databases() WHERE database_name = current_database()").fetchall()
    if not got or not got[0][0] or not r.has_trials:
        return
    s = AR.summary(con, Path(got[0][0]), seed=r.seed)
    if s is None:
        return
    d.h(2, "Covert runs rated by eye")
    d.p(f"The paper identified each covert run's goal by eye from a plot of it (Section 7). "
        f"{len(s['raters'])} rater(s) did the same on this log's {s['deck']} covert runs with the blinded rating page "
        f"(`explore --rate RATER`; {s['records']} answers in `{Path(s['file']).name}`).")
    d.ul(AR.describe())
    d.table(s["split"])
    if len(s["kappa"]):
        d.p("Agreement, Cohen's κ with its 95 % bootstrap interval:")
        d.table(AR.kappa_text(s["kappa"]))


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
    r = results
    plan = data.plan_from_log(con)
    extras = _extras(con, r, plan)  # while the figures are drawn
    t1 = time.perf_counter()
    figures = draw_figures(con, out / "figures", r) if drawing is None else drawing.results(figure_names(con))
    timing = {"analysis": analysis_seconds, "figures": time.perf_counter() - t1}
    doc = build(r, plan, figures, timing, extras=extras)
    section_ratings(doc, con, r)
    out.mkdir(parents=True, exist_ok=True)
    md, htm = out / "report.md", out / "report.html"
    write_text(md, doc.markdown(out))
    write_text(htm, doc.html(f"psl_repro report {r.run.get('run_id') or ''}"))
    return md, htm


def analyse(con, drawing: Drawing):
    """``(results.compute, its seconds)`` with the figures drawn beside it: those that need only the
    log from the start, Figures 10-11 and the diagnostic once results.figure_parts is done, Figure 7
    after the rest (docs/performance.md, Report). ``drawing.results()`` then waits for them."""
    from analysis import install_views, results as R
    from paper_figures.common import Log

    install_views(con)
    log = Log(con)
    names = figure_names(con)
    for name in names:
        if name not in FROM_PARTS + FROM_RESULTS:
            drawing.add(name, log)
    t0 = time.perf_counter()
    parts = R.figure_parts(con, plan=log.plan())
    log.add(**parts)
    for name in names:
        if name in FROM_PARTS:
            drawing.add(name, log)
    r = R.compute(con, parts=parts)
    seconds = time.perf_counter() - t0
    log.results = r
    for name in names:
        if name in FROM_RESULTS:
            drawing.add(name, log)
    return r, seconds


def write_text(path: Path, text: str) -> Path:
    """The one place a report file is written (the run report's and the sweep report's): whole or
    not at all, through a temporary name (docs/failure.md)."""
    atomic.write_text(Path(path), text)
    return Path(path)


def finish_run(con, out: Path, say=print, workers: int | None = None) -> None:
    """The analysis with the figures drawn beside it (:func:`analyse`), its printed tables and the
    report. The report's "figures" time is what the figures add after the analysis. ``workers``:
    figure worker processes (default FIGURE_WORKERS; 0: drawn in this process after the analysis)."""
    t0 = time.perf_counter()
    with Drawing(Path(out) / "figures", workers) as drawing:  # first: the worker imports while this process does
        from analysis import recognition as AR, results as R

        r, t_analysis = analyse(con, drawing)
        if AR.goalless(r.trials):  # λ modes all, recognition: no goal to judge (docs/recognition.md)
            say("where the robot goes from each start (λ mode " + ", ".join(AR.lambda_modes(r.trials)) + "):")
            say(AR.reached_shares(r.trials, seed=r.seed).to_string(index=False))
        else:
            R.print_tables(r, say)
        md, htm = write_report(con, out, say, results=r, analysis_seconds=t_analysis, drawing=drawing)
    say(f"report: {md} and {htm} ({time.perf_counter() - t0:.1f} s)")
