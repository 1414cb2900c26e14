"""``recognize``: recognising a behaviour while it is shown (docs/recognition.md).

Section 4.3 notes that λ "can be computed dynamically, using a method for behavior recognition";
the authors' ``PslRecognitionApp`` fed held-out demonstrations to a trained library and followed
the context confidence γ (eq. 15) over time for five widths σ. Here: for each demonstration, a
model trained on the others (leave-one-out) predicts every event of the held-out one from its
predecessors, each context by itself (``Learner.predict_with_contexts``); the prediction error δ
(eq. 14) of each context is computed once, and γ for every σ from it. The overt trials of the
novel conditions (routes never demonstrated) are streams too, recognised by a model on all
demonstrations and scored against the goal's context that drove them; so are the
teleoperator's drives along novel routes (``[routes.<name>]``, kind "novel_teleop"), scored
against the context of the behaviour ending at the route's goal.

The metrics are small pure functions (:func:`stream_metrics`, :func:`time_to_recognition`,
:func:`confusion`, :func:`summarize`). Results go to the tables ``recognitions``,
``recognition_streams`` and ``recognition_signals`` (README). Engine layer: it reads and
writes the log, never analysis/ (docs/architecture.md).
"""

from __future__ import annotations

import concurrent.futures as cf
import datetime as dt
import json
import multiprocessing as mp
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from psl_repro import eventlog
from psl_repro import events as E
from psl_repro.errors import UsageError
from psl_repro.psl import ContextConfidence, prediction_error
from psl_repro.world.kinematics import DT


# ------------------------------------------------------------------ metrics (pure)
@dataclass(frozen=True)
class StreamMetrics:
    """How one stream was recognised at one σ (docs/recognition.md, Metrics)."""

    n_steps: int
    final_guess: str | None  # the context of the largest γ at the last step; None: a tie
    final_correct: bool  # final_guess is the true behaviour
    fraction_right: float  # share of steps whose largest γ is the true behaviour's
    recognition_step: int | None  # first step from which the largest γ stays right; None: never
    recognition_fraction: float | None  # recognition_step / n_steps


@dataclass(frozen=True)
class Summary:
    """Metrics over many streams at one σ."""

    n: int
    n_final_correct: int
    final_accuracy: float
    mean_fraction_right: float
    median_recognition_fraction: float  # never recognised counts as 1.0 (the whole stream)
    n_recognised: int


def winners(gamma: np.ndarray) -> np.ndarray:
    """Per step, the index of the strictly largest γ, or -1 on a tie (uniform γ names no one)."""
    g = np.asarray(gamma, dtype=float)
    top = g.max(axis=1, keepdims=True)
    unique = (g == top).sum(axis=1) == 1
    return np.where(unique, g.argmax(axis=1), -1)


def time_to_recognition(right: Sequence[bool]) -> int | None:
    """The first step k with ``right[k:]`` all true; None when the last step is wrong (or none)."""
    r = np.asarray(right, dtype=bool)
    if not r.size or not r[-1]:
        return None
    wrong = np.flatnonzero(~r)
    return int(wrong[-1] + 1) if wrong.size else 0


def stream_metrics(gamma: np.ndarray, contexts: Sequence[str], truth: str) -> StreamMetrics:
    """The metrics of one stream's γ (T, C) against its true context."""
    if truth not in contexts:
        raise ValueError(f"truth: {truth!r} is not one of the contexts {list(contexts)}")
    w = winners(gamma)
    right = w == list(contexts).index(truth)
    n = len(w)
    k = time_to_recognition(right)
    guess = None if not n or w[-1] < 0 else contexts[int(w[-1])]
    return StreamMetrics(n, guess, guess == truth, float(right.mean()) if n else 0.0, k,
                         None if k is None else k / n)


def confusion(truths: Sequence[str], guesses: Sequence[str | None], labels: Sequence[str]) -> np.ndarray:
    """Counts (len(labels), len(labels) + 1): rows the true behaviour, columns the final guess,
    the last column a tie (no guess)."""
    idx = {c: i for i, c in enumerate(labels)}
    out = np.zeros((len(labels), len(labels) + 1), dtype=int)
    for t, g in zip(truths, guesses):
        out[idx[t], len(labels) if g is None else idx[g]] += 1
    return out


def summarize(metrics: Sequence[StreamMetrics]) -> Summary:
    n = len(metrics)
    k = sum(m.final_correct for m in metrics)
    frac = [1.0 if m.recognition_fraction is None else m.recognition_fraction for m in metrics]
    return Summary(n, k, k / n if n else float("nan"),
                   float(np.mean([m.fraction_right for m in metrics])) if n else float("nan"),
                   float(np.median(frac)) if n else float("nan"),
                   sum(m.recognition_step is not None for m in metrics))


def gamma_track(delta: np.ndarray, contexts: Sequence[str], sigma: float) -> np.ndarray:
    """γ over a stream (eq. 15, as in the trials: psl_repro.psl.ContextConfidence): uniform at the
    first step, then updated by each row of δ (T, C); a row of NaN (no error yet) leaves it."""
    conf = ContextConfidence(contexts, sigma=sigma)
    out = np.empty((len(delta), len(contexts)))
    for t, d in enumerate(np.asarray(delta, dtype=float)):
        out[t] = conf.gamma if np.isnan(d).all() else conf.update(d)
    return out


#: Early recognition (issue 30): is the largest γ the true behaviour's at these shares of a stream?
#: Final accuracy is nearly free (the three starts differ); these are not.
EARLY = (0.10, 0.25)


def right_at(gamma: np.ndarray, contexts: Sequence[str], truth: str, fractions=EARLY) -> dict[float, bool]:
    """Per fraction f: whether the strictly largest γ at step ⌊f · T⌋ is the true context's."""
    w = winners(gamma)
    k = list(contexts).index(truth)
    n = len(w)
    return {f: bool(n) and bool(w[min(n - 1, int(f * n))] == k) for f in fractions}


def nested_sigma(inner_deltas: Sequence[np.ndarray], truths: Sequence[str], contexts: Sequence[str],
                 sigmas: Sequence[float]) -> float:
    """The σ an inner leave-one-out chooses: each inner held-out stream's δ (a model without it and
    without the outer one) judged at every σ, and best_sigma over their summaries. The outer
    stream is never seen."""
    by = {float(s): summarize([stream_metrics(gamma_track(d, contexts, float(s)), contexts, t)
                               for d, t in zip(inner_deltas, truths)]) for s in sigmas}
    return best_sigma(by)


def best_sigma(by_sigma: dict[float, Summary]) -> float:
    """The σ of the highest final accuracy, then the earliest median recognition, then the smallest σ."""
    return min(by_sigma, key=lambda s: (-by_sigma[s].final_accuracy, by_sigma[s].median_recognition_fraction, s))


# ------------------------------------------------------------------ streams and their δ
@dataclass
class Stream:
    stream_id: int
    kind: str  # "holdout" (a demonstration), "novel_overt" (an overt trial of a novel condition) or
    # "novel_teleop" (the teleoperator's drive along a novel route)
    truth: str  # the true behaviour's context (novel: the context of the behaviour ending at the goal)
    events: np.ndarray  # (T, D), e_t = (u_{t-1}, y_t)
    demo_id: int | None = None
    trial_id: int | None = None
    condition: str | None = None  # novel_overt: the trial's condition; novel_teleop: the route's name


def stream_deltas(model, events: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """δ (T, C): row t holds each context's error on e_t of its prediction from e_1..e_{t-1}
    (eq. 14; 1 where a context predicted nothing), row 0 NaN. Every context is active."""
    contexts = tuple(model.contexts)
    widths = np.asarray(model.params.widths)
    lam = {c: 1.0 for c in contexts}
    window = model.history_length
    out = np.full((len(events), len(contexts)), np.nan)
    prev = None
    for t in range(len(events)):
        if prev is not None:
            out[t] = [prediction_error(events[t], prev[c], widths) for c in contexts]
        _, prev = model.predict_with_contexts(events[max(0, t + 1 - window): t + 1], lam, rng)
    return out


def _job(config, demos, epochs: int, seed: int, streams: list[Stream]) -> tuple[list[np.ndarray], tuple, float]:
    """Train on ``demos`` (seed: ``seeding.recognition_seed``) and return each stream's δ."""
    from psl_repro.learners import fit_learner

    t0 = time.perf_counter()
    model, _, _ = fit_learner(config, demos, epochs, seed)
    rng = np.random.default_rng(seed)  # the combined prediction's draws; δ uses none of them
    return [stream_deltas(model, s.events, rng) for s in streams], tuple(model.contexts), time.perf_counter() - t0


def _init_worker() -> None:
    from psl_repro.workers import exit_with_parent

    exit_with_parent()


# ------------------------------------------------------------------ reading the log
def trial_streams(con, plan, first_id: int) -> list[Stream]:
    """The overt trials of the novel conditions (a start and goal no demonstration joined), goal λ mode only."""
    demonstrated = {f"{b.start}-{b.goal}" for b in plan.behaviors}
    rows = con.execute("SELECT trial_id, condition, context FROM trials WHERE mode = 'overt' AND goal_area IS NOT NULL "
                       "AND coalesce(lambda_mode, 'goal') = 'goal' ORDER BY trial_id").fetchall()
    rows = [r for r in rows if r[1] not in demonstrated]
    if not rows:
        return []
    ev = con.execute("SELECT trial_id, u_lin, u_ang, laser FROM trial_events WHERE trial_id IN "
                     f"({', '.join(str(int(r[0])) for r in rows)}) ORDER BY trial_id, step").fetchnumpy()
    ids = ev["trial_id"]
    out = []
    for i, (tid, cond, ctx) in enumerate(rows):
        sel = ids == tid
        laser = eventlog.read_laser(ev["laser"][sel])
        out.append(Stream(first_id + i, "novel_overt", ctx, E.events_from_log(
            np.asarray(ev["u_lin"][sel], float), np.asarray(ev["u_ang"][sel], float), laser),
            trial_id=int(tid), condition=cond))
    return out


def novel_routes(plan, routes_file: Path | None = None) -> tuple:
    """The novel routes to drive (docs/recognition.md): those the map names, and those of
    ``routes_file`` (default: the packaged ones when the map is the default apartment)."""
    from psl_repro.world.floorplan import default_routes, load_routes

    return plan.routes + (load_routes(routes_file, plan) if routes_file is not None else default_routes(plan))


def teleop_streams(plan, routes, seed: int, first_id: int, say=print) -> list[Stream]:
    """The teleoperator's drive along each novel route (``record.drive_route``: seed
    ``seeding.novel_drive_seed(seed, name)``); a drive that misses its goal is left out, in one line."""
    from psl_repro.demos.record import drive_route

    out = []
    for r in routes:
        d, problems = drive_route(plan, r, seed)
        if problems:
            say(f"recognize: novel route {r.name} ({r.start} -> {r.goal}, seed {d.seed}) left out: {'; '.join(problems)}")
            continue
        out.append(Stream(first_id + len(out), "novel_teleop", r.context, d.events, condition=r.name))
    return out


def _run_config(con, learner: str | None, knn_k: int | None):
    """The learner as the log's run configured it (its PSL overrides), or the defaults."""
    from psl_repro.config import PSLOverrides, RunConfig

    row = eventlog.one(con, "SELECT value FROM meta WHERE key = 'config_json'")
    logged = json.loads(row[0]) if row else {}
    try:
        overrides = PSLOverrides.from_pairs(logged.get("psl_overrides") or [])
    except (TypeError, ValueError) as exc:
        raise UsageError(f"config_json: psl_overrides: {exc}") from None
    return RunConfig(profile="paper", learner=learner or logged.get("learner", "psl"),
                     knn_k=knn_k or logged.get("knn_k", 1), psl_overrides=overrides)


# ------------------------------------------------------------------ the command
def _plan(con):
    from psl_repro.world.floorplan import load_map_from_source

    row = eventlog.one(con, "SELECT m.name, m.source FROM maps m JOIN (SELECT map_id, count(*) AS n FROM demos "
                            "GROUP BY map_id) d USING (map_id) ORDER BY d.n DESC LIMIT 1")
    return None if row is None else load_map_from_source(row[1], row[0])


def recognize(db: Path, settings, learner: str | None = None, knn_k: int | None = None, epochs: int = 8,
              seed: int = 0, workers: int = 1, novel: bool = True, routes: Path | None = None, say=print) -> str:
    """Leave-one-out recognition of a log's demonstrations (and its novel streams: overt trials,
    drives along novel routes, ``routes`` a routes file) at every σ of ``settings``
    (config.RecognitionSettings); writes the recognition tables; returns the id."""
    from psl_repro.demos.record import load_demos
    from psl_repro.progress import Lines
    from psl_repro.seeding import recognition_seed

    db = Path(db)
    t_start = time.perf_counter()
    # missing, truncated, corrupt, not a log, another version, no demonstrations: one line
    con = eventlog.open_checked(db, "recognize", ("demonstrations",))
    try:
        demos = load_demos(con)
        if len(demos) < 2:
            raise UsageError(f"{db}: holds 1 demonstration; leave-one-out needs at least 2")
        config = _run_config(con, learner, knn_k)
        plan = _plan(con) if novel else None
        extra = trial_streams(con, plan, len(demos)) if plan is not None else []
    finally:
        con.close()
    if routes is not None and plan is None:
        raise UsageError(f"--routes {routes}: " + ("given with --no-novel" if not novel else
                                                    f"{db} holds no map to check the routes against"))
    to_drive = novel_routes(plan, routes) if plan is not None else ()  # a bad routes file: one line, before the work
    eventlog.open_log(db).close()  # refuses a locked or unwritable log before the work
    if to_drive:
        extra += teleop_streams(plan, to_drive, seed, len(demos) + len(extra), say)
    holdouts = [Stream(i, "holdout", d.context, d.events, demo_id=d.demo_id) for i, d in enumerate(demos)]
    jobs = [([d for d in demos if d.demo_id != h.demo_id], recognition_seed(seed, h.demo_id), [h]) for h in holdouts]
    if extra:
        jobs.append((demos, recognition_seed(seed, None), extra))
    n_outer = len(jobs)
    pairs: dict[int, tuple[int, int]] = {}  # job index -> the two left-out demos (nested: inner folds)
    if settings.nested:
        from psl_repro.seeding import recognition_pair_seed

        for i, a in enumerate(holdouts):
            for b in holdouts[i + 1:]:
                pairs[len(jobs)] = (a.demo_id, b.demo_id)
                jobs.append(([d for d in demos if d.demo_id not in (a.demo_id, b.demo_id)],
                             recognition_pair_seed(seed, a.demo_id, b.demo_id), [a, b]))
    how = f"{config.learner}, {epochs} epochs each" if config.learner == "psl" else f"{config.learner}, k = {config.knn_k}"
    n_kind = {k: sum(st.kind == k for st in extra) for k in NOVEL_KINDS}
    say(f"recognize: {len(holdouts)} held-out demonstrations ({how})"
        + (f", {n_kind['novel_overt']} overt runs of novel conditions" if n_kind["novel_overt"] else "")
        + (f", {n_kind['novel_teleop']} drives along novel routes" if n_kind["novel_teleop"] else "")
        + f"; σ = {list(settings.sigmas)}"
        + (f"; nested σ: {len(jobs) - n_outer} more models, one per pair of demonstrations" if settings.nested else ""))
    deltas: dict[int, np.ndarray] = {}
    inner: dict[tuple[int, int], np.ndarray] = {}  # (outer demo_id, inner demo_id) -> δ of the inner stream
    contexts: tuple = ()
    train_s = 0.0
    jobs = [j + (pairs[i],) if i in pairs else j for i, j in enumerate(jobs)]
    bar = _bar(len(jobs))
    lines = Lines("recognize: models", len(jobs), enabled=None if bar.disable else False)

    def done(result, job) -> None:
        nonlocal contexts, train_s
        ds, ctx, secs = result
        if contexts and ctx != contexts:
            raise UsageError(f"recognize: models disagree on the contexts ({contexts} against {ctx})")
        contexts, train_s = ctx, train_s + secs
        if len(job) > 3:  # an inner-fold model: without job[3] = (a, b)
            a, b = job[3]
            inner[(b, a)], inner[(a, b)] = ds[0], ds[1]
        else:
            for st, d in zip(job[2], ds):
                deltas[st.stream_id] = d
        bar.update(1)
        lines.tick()

    try:
        if workers <= 1 or len(jobs) <= 1:
            for job in jobs:
                done(_job(config, job[0], epochs, job[1], job[2]), job)
        else:
            from psl_repro.workers import signals_deferred, stop_pool

            with cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                        initializer=_init_worker) as pool:
                try:
                    with signals_deferred():
                        futures = {pool.submit(_job, config, j[0], epochs, j[1], j[2]): j for j in jobs}
                    for fut in cf.as_completed(futures):
                        done(fut.result(), futures[fut])
                except BaseException:
                    stop_pool(pool)
                    raise
    finally:
        bar.close()
    streams = holdouts + extra
    rec_id = f"r-{dt.datetime.now().strftime('%Y%m%dT%H%M%S')}-{config.learner}-seed{seed}"
    tables, by_sigma = results_tables(rec_id, streams, deltas, contexts, settings.sigmas)
    best = best_sigma(by_sigma["holdout"])
    nested = nested_results(holdouts, deltas, inner, contexts, settings.sigmas) if settings.nested else None
    early = early_shares(holdouts, deltas, contexts, settings.sigmas)
    seconds = time.perf_counter() - t_start
    run = {"recognition_id": [rec_id], "created_at": [dt.datetime.now()], "learner": [config.learner],
           "holdout": [settings.holdout], "epochs": [epochs if config.learner == "psl" else None], "seed": [seed],
           "sigmas_json": [json.dumps(list(map(float, settings.sigmas)))], "best_sigma": [best],
           "n_holdout": [len(holdouts)], "n_novel": [len(extra)], "train_seconds": [train_s], "seconds": [seconds],
           "config_json": [json.dumps({"learner": config.learner, "knn_k": config.knn_k,
                                       "psl_overrides": [list(x) for x in config.psl_overrides.pairs()],
                                       **({"nested": nested} if nested is not None else {})}, sort_keys=True)]}
    con = eventlog.open_log(db)
    try:
        with eventlog.transaction(con):
            eventlog.append(con, "recognitions", run)
            eventlog.append(con, "recognition_streams", tables["streams"])
            eventlog.append(con, "recognition_signals", tables["signals"])
    finally:
        con.close()
    for sigma, sm in by_sigma["holdout"].items():
        say(f"  σ = {sigma:g}: final {sm.n_final_correct} of {sm.n} held-out demonstrations right, "
            f"{sm.mean_fraction_right:.0%} of steps right, median time to recognition "
            f"{sm.median_recognition_fraction:.1%} of the demonstration, right at "
            + ", ".join(f"{f:.0%}: {early[sigma][f]} of {sm.n}" for f in EARLY)
            + ("  <- best on the held-out results (chosen on the test set)" if sigma == best else ""))
    if nested is not None:
        say(f"  nested σ (chosen by the inner leave-one-out, the held-out demonstration unseen): "
            + ", ".join(f"{k:g} in {v} folds" for k, v in sorted(nested["sigma_counts"].items()))
            + f"; at it: final {nested['final_right']} of {nested['n']} right, median time to recognition "
              f"{nested['median_recognition_fraction']:.1%}, right at "
            + ", ".join(f"{float(f):.0%}: {k} of {nested['n']}" for f, k in nested["right_at"].items()))
    for kind, what in NOVEL_KINDS.items():
        for sigma, sm in by_sigma.get(kind, {}).items():
            say(f"  {kind} σ = {sigma:g}: final {sm.n_final_correct} of {sm.n} {what} on the goal's context, "
                f"{sm.mean_fraction_right:.0%} of steps, median time to recognition "
                f"{sm.median_recognition_fraction:.1%}{'  <- best' if sigma == best else ''}")
    for row in route_lines(tables["streams"], best):
        say(row)
    say(f"recognize: {rec_id} written to {db} in {seconds:.1f} s")
    return rec_id


def early_shares(holdouts: list[Stream], deltas: dict, contexts: tuple, sigmas) -> dict[float, dict[float, int]]:
    """Per σ: how many held-out demonstrations are right at each fraction of EARLY."""
    out = {}
    for sigma in map(float, sigmas):
        r = [right_at(gamma_track(deltas[h.stream_id], contexts, sigma), contexts, h.truth) for h in holdouts]
        out[sigma] = {f: int(sum(x[f] for x in r)) for f in EARLY}
    return out


def nested_results(holdouts: list[Stream], deltas: dict, inner: dict, contexts: tuple, sigmas) -> dict:
    """Per outer fold the σ of its inner leave-one-out, and the outer results at those σ (JSON-ready)."""
    chosen, ms, early = {}, [], []
    for h in holdouts:
        others = [j for j in holdouts if j.demo_id != h.demo_id]
        s = nested_sigma([inner[(h.demo_id, j.demo_id)] for j in others], [j.truth for j in others], contexts, sigmas)
        chosen[int(h.demo_id)] = s
        g = gamma_track(deltas[h.stream_id], contexts, s)
        ms.append(stream_metrics(g, contexts, h.truth))
        early.append(right_at(g, contexts, h.truth))
    sm = summarize(ms)
    counts: dict[float, int] = {}
    for v in chosen.values():
        counts[v] = counts.get(v, 0) + 1
    return {"sigma_by_demo": {str(k): v for k, v in chosen.items()}, "sigma_counts": counts,
            "n": sm.n, "final_right": sm.n_final_correct, "median_recognition_fraction": sm.median_recognition_fraction,
            "mean_fraction_right": sm.mean_fraction_right,
            "right_at": {f"{f:g}": int(sum(e[f] for e in early)) for f in EARLY}}


#: the kinds of novel streams and what the printed summary calls them (docs/recognition.md)
NOVEL_KINDS = {"novel_overt": "overt runs of novel conditions", "novel_teleop": "drives along novel routes"}


def route_lines(rows: dict, sigma: float) -> list[str]:
    """One printed line per drive along a novel route at ``sigma`` (recognition_streams rows)."""
    out = []
    for i, kind in enumerate(rows["kind"]):
        if kind != "novel_teleop" or rows["sigma"][i] != sigma:
            continue
        k, frac = rows["recognition_s"][i], rows["recognition_fraction"][i]
        out.append(f"    route {rows['condition'][i]} (truth {rows['truth'][i]}, {rows['duration_s'][i]:.1f} s): final "
                   f"{rows['final_guess'][i] or 'a tie'}{' (right)' if rows['final_correct'][i] else ''}, "
                   f"{rows['fraction_right'][i]:.0%} of steps right, "
                   + ("never recognised" if k is None else f"recognised after {k:.2f} s ({frac:.1%})"))
    return out


def _bar(total: int):
    import os
    import sys

    from tqdm import tqdm

    show = sys.stderr.isatty() and os.environ.get("PSL_REPRO_NO_PROGRESS") is None
    return tqdm(total=total, desc="recognize", unit="model", disable=not show, leave=False)


def results_tables(rec_id: str, streams: list[Stream], deltas: dict[int, np.ndarray], contexts: tuple,
                   sigmas) -> tuple[dict, dict[float, Summary]]:
    """The rows of recognition_streams (stream × σ) and recognition_signals (held-out stream × σ ×
    step × context), and the summary per kind of stream and σ (``by_sigma[kind][σ]``; holdout always)."""
    rows: dict[str, list] = {k: [] for k in ("recognition_id", "stream_id", "kind", "demo_id", "trial_id", "condition",
                                             "truth", "sigma", "n_steps", "duration_s", "final_guess", "final_correct",
                                             "fraction_right", "recognition_step", "recognition_s",
                                             "recognition_fraction")}
    sig: dict[str, list] = {k: [] for k in ("stream_id", "sigma", "step", "context", "delta", "gamma")}
    kinds = dict.fromkeys(["holdout"] + [st.kind for st in streams])
    by_sigma: dict[str, dict[float, Summary]] = {k: {} for k in kinds}
    C = len(contexts)
    for sigma in map(float, sigmas):
        metrics: dict[str, list[StreamMetrics]] = {k: [] for k in kinds}
        for st in streams:
            d = deltas[st.stream_id]
            g = gamma_track(d, contexts, sigma)
            m = stream_metrics(g, contexts, st.truth)
            metrics[st.kind].append(m)
            if st.kind == "holdout":
                n = len(d)
                sig["stream_id"].append(np.full(n * C, st.stream_id, dtype=np.int32))
                sig["sigma"].append(np.full(n * C, sigma))
                sig["step"].append(np.repeat(np.arange(n, dtype=np.int32), C))
                sig["context"].append(np.tile(np.array(contexts, dtype=object), n))
                sig["delta"].append(d.ravel())
                sig["gamma"].append(g.ravel())
            for k, v in (("recognition_id", rec_id), ("stream_id", st.stream_id), ("kind", st.kind),
                         ("demo_id", st.demo_id), ("trial_id", st.trial_id), ("condition", st.condition),
                         ("truth", st.truth), ("sigma", sigma), ("n_steps", m.n_steps),
                         ("duration_s", m.n_steps * DT), ("final_guess", m.final_guess),
                         ("final_correct", m.final_correct), ("fraction_right", m.fraction_right),
                         ("recognition_step", m.recognition_step),
                         ("recognition_s", None if m.recognition_step is None else m.recognition_step * DT),
                         ("recognition_fraction", m.recognition_fraction)):
                rows[k].append(v)
        for k in kinds:
            by_sigma[k][sigma] = summarize(metrics[k])
    signals = {k: np.concatenate(v) if v else np.array([]) for k, v in sig.items()}
    n = len(signals["step"])
    signals = {"recognition_id": np.full(n, rec_id, dtype=object), **signals}
    return {"streams": rows, "signals": signals}, by_sigma
