"""``simulate``: a covert simulation (Section 4.3, eqs. 12-13) from the command line.

PSL is given one percept, ``e_1 = (∅, y_1)`` (no command before the first scan), and the
goal's responsibility (λ = 1 for the goal's context, 0.1 for the others); each predicted event
is fed back as the next one, as :meth:`psl_repro.psl.PSL.simulate` does. Works on any log
with demonstrations, imported ones included (``import-demos``, then ``train``): the start
percept is a demonstration's first scan (``--start-demo``) or 20 sector ranges in metres from
a file (``--start-scan``). Prints where the imagined events came from (the demonstration and
step of each drawn hypothesis's target, docs/psl.md "Provenance") and, where the
demonstrations have poses, the imagined places; ``--out DIR`` writes every step to ``DIR/simulation.csv``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from psl_repro import events as E
from psl_repro.errors import UsageError
from psl_repro import paths
from psl_repro.paths import arg as path_arg


MAX_STEPS = 100_000


def read_scan(path: Path) -> np.ndarray:
    """20 sector ranges (metres) from a text file: numbers separated by commas, spaces or newlines."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise UsageError(f"--start-scan {path}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise UsageError(f"--start-scan {path}: not a text file of numbers (not UTF-8)") from None
    try:
        vals = np.array([float(v) for v in text.replace(",", " ").split()], dtype=float)
    except ValueError as exc:
        raise UsageError(f"--start-scan {path}: not a list of numbers ({exc})") from None
    if vals.shape != (E.N_SECTORS,):
        raise UsageError(f"--start-scan {path}: expected {E.N_SECTORS} sector ranges in metres, found {len(vals)}")
    if not np.all(np.isfinite(vals)) or (vals < 0).any():
        raise UsageError(f"--start-scan {path}: ranges must be finite and >= 0")
    return vals


def goal_context(goal: str, psl, demos) -> str:
    """A context name, or a behaviour's (from the log's demonstrations)."""
    if goal in psl.contexts:
        return goal
    by_behavior = {d.behavior: d.context for d in demos}
    if goal in by_behavior and by_behavior[goal] in psl.contexts:
        return by_behavior[goal]
    known = sorted(set(psl.contexts) | set(by_behavior))
    raise UsageError(f"--goal {goal}: not a context or behaviour of the model (known: {', '.join(known)})")


MIN_STRETCH = 10  # steps: shorter stretches from one demonstration are counted, not listed


def _place_goal(db: Path, px: np.ndarray, py: np.ndarray) -> str | None:
    """Which goal circle the imagined places enter first (the place judgement, docs/psl.md
    "Goals"), when the log has a floor plan; None when it has none."""
    from analysis import data
    from psl_repro import eventlog
    from psl_repro.trials.runner import place_reach

    con = eventlog.open_log(Path(db), read_only=True)
    try:
        plan = data.plan_from_log(con)
        dt = eventlog.step_seconds(con)
    except UsageError:
        return None
    finally:
        con.close()
    if not np.isfinite(px).any():
        return None
    goal, step = place_reach(px, py, {g: plan.goal_circle(g) for g in plan.goal_areas})
    return "enters no goal circle" if goal is None else f"first enters the {goal} goal circle at step {step} " \
                                                        f"({step * dt:.2f} s)"


def segments(demo_ids: np.ndarray, steps: np.ndarray) -> list[tuple[int, int, int, int, int]]:
    """Runs of consecutive simulated steps drawn from one demonstration:
    (first sim step, last sim step, demo id, its first step, its last step); -1 where none drove."""
    out = []
    i = 0
    while i < len(demo_ids):
        j = i
        while j + 1 < len(demo_ids) and demo_ids[j + 1] == demo_ids[i]:
            j += 1
        out.append((i, j, int(demo_ids[i]), int(steps[i]), int(steps[j])))
        i = j + 1
    return out


def simulate(db: Path, goal: str, model: Path | None = None, start_demo: int | None = None,
             start_scan: Path | None = None, steps: int = 1000, seed: int = 0, out: Path | None = None, say=print):
    from psl_repro import eventlog
    from psl_repro.demos.record import load_demos
    from psl_repro.learners import load_model
    from psl_repro.psl import PSL
    from psl_repro.trials.from_demos import demo_places
    from psl_repro.trials.runner import TrialSettings

    con = eventlog.open_checked(Path(db), "simulate", ("demonstrations",))
    try:
        demos = load_demos(con)
        if model is None:
            row = eventlog.one(con, "SELECT model_file FROM models ORDER BY rowid DESC LIMIT 1")
            if row is None:
                raise UsageError(f"{db}: holds no model; train one (train --db {db}) or pass --model")
            model = Path(row[0]) if Path(row[0]).is_absolute() else Path(db).parent / row[0]
    finally:
        con.close()
    if not demos:
        raise UsageError(f"{db}: holds no demonstrations")
    if not Path(model).is_file():
        raise UsageError(f"--model {model}: no such file")
    try:
        psl = load_model(model)
    except (ValueError, OSError) as exc:
        raise UsageError(f"--model {model}: {exc}") from None
    if not isinstance(psl, PSL):
        raise UsageError(f"--model {model}: a {type(psl).__name__} baseline; simulate needs a PSL model")
    ctx = goal_context(goal, psl, demos)
    if start_scan is not None:
        scan, where = read_scan(start_scan), f"the scan in {start_scan}"
    else:
        by_id = {d.demo_id: d for d in demos}
        if start_demo is None:
            start_demo = next(d.demo_id for d in demos)
        if start_demo not in by_id:
            raise UsageError(f"--start-demo {start_demo}: no such demonstration (ids: "
                             f"{', '.join(str(i) for i in sorted(by_id))})")
        scan, where = by_id[start_demo].laser[0].astype(float), f"the first scan of demo {start_demo} " \
                                                                 f"({by_id[start_demo].behavior})"
    ts = TrialSettings()
    lam = {c: (ts.lam_goal if c == ctx else ts.lam_other) for c in psl.contexts}
    first = E.make_event(0.0, 0.0, scan)
    first[E.MOTOR] = np.nan  # e_1 = (∅, y_1), Section 4.3
    sim = psl.simulate(first, lam, steps, np.random.default_rng(seed))
    n = len(sim.events) - 1
    src = sim.sources if sim.sources is not None else np.full((n, 2), -1)
    places = demo_places(demos)
    try:
        places.check_sources(src)
    except ValueError as exc:
        raise UsageError(f"--model {model}: {exc}; was it trained on this log's demonstrations?") from None
    demo_id, px, py = places.lookup(src[:, 0], src[:, 1])
    ids = np.ma.filled(demo_id, -1)
    end = f"nothing matched at step {n}" if sim.ended_early else f"{n} steps (--steps)"
    say(f"covert simulation towards {ctx} (λ = {ts.lam_goal:g}, others {ts.lam_other:g}) from {where}, seed {seed}: "
        f"{n} predicted events, ended: {end}")
    behavior = {d.demo_id: d.behavior for d in demos}
    used, counts = np.unique(ids[ids >= 0], return_counts=True)
    say("  steps per demonstration: " + ", ".join(f"demo {d} ({behavior.get(int(d), '?')}) {c}"
                                                 for d, c in sorted(zip(used, counts), key=lambda dc: -dc[1])))
    short = []
    for a, b, d, s0, s1 in segments(ids, src[:, 1]):
        if d < 0 or b - a + 1 < MIN_STRETCH:
            short.append(b - a + 1)
            continue
        place = ""
        if np.isfinite(px[a]) and np.isfinite(px[b]):
            place = f", imagined place ({px[a]:.2f}, {py[a]:.2f}) -> ({px[b]:.2f}, {py[b]:.2f})"
        say(f"  steps {a + 1}-{b + 1}: demo {d} ({behavior.get(d, '?')}) steps {s0}-{s1}{place}")
    if short:
        say(f"  and {len(short)} stretches under {MIN_STRETCH} steps ({sum(short)} steps)")
    goal = _place_goal(db, px, py)
    if goal is not None:
        say(f"  imagined place: {goal}")
    if out is not None:
        import pandas as pd

        ev = sim.events
        df = pd.DataFrame({"step": np.arange(len(ev)), "u_ang": ev[:, E.U_ANG], "u_lin": ev[:, E.U_LIN]})
        for i in range(E.N_SECTORS):
            df[f"laser_{i}"] = ev[:, E.LASER][:, i]
        pad = lambda a, fill: np.concatenate([[fill], a])  # noqa: E731  (row 0 is the given percept)
        df["source_demo_id"] = pad(ids, -1)
        df["source_step"] = pad(src[:, 1], -1)
        df["place_x"], df["place_y"] = pad(px, np.nan), pad(py, np.nan)
        from psl_repro.atomic import replacing

        with replacing(out) as tmp:  # whole or not at all (docs/failure.md)
            df.to_csv(tmp, index=False)
        say(f"written to {out}")
    return sim


def add_parser(sub) -> None:
    from psl_repro.explore.options import int_option

    p = sub.add_parser(
        "simulate", help="run a covert simulation (imagined trip) from one percept, e.g. on imported demonstrations",
        description="Covert mode (Section 4.3): PSL imagines a trip towards --goal from one start percept, feeding "
                    "each predicted event back as the next. The log gives the demonstrations (imported ones too) "
                    "and, by default, the model; prints where the imagined events came from.")
    p.add_argument("--db", type=path_arg, required=True, help="a log with demonstrations (run-all, demonstrate or import-demos)")
    p.add_argument("--model", type=path_arg, default=None, help="a PSL model file (default: the log's newest model)")
    p.add_argument("--goal", required=True, help="the goal: a context or behaviour name, e.g. ToKitchen")
    start = p.add_mutually_exclusive_group()
    start.add_argument("--start-demo", type=int_option("--start-demo", 0, 2**31 - 1), default=None, metavar="ID",
                       help="start from this demonstration's first scan (default: the first demonstration)")
    start.add_argument("--start-scan", type=path_arg, default=None, metavar="FILE",
                       help=f"start from {E.N_SECTORS} sector ranges in metres in a text file")
    p.add_argument("--steps", type=int_option("--steps", 1, MAX_STEPS), default=1000, help="at most this many predicted events (default 1000 = 50 s)")
    from psl_repro.config import find
    from psl_repro.settings import add_option

    add_option(p, find("seed"), default=0, help="seed of PSL's draws (default 0)")
    p.add_argument("--out", type=paths.folder_arg("simulate", {".csv"}, "the steps go to DIR/simulation.csv"),
                   default=None, metavar="DIR",
                   help="write every step to DIR/simulation.csv")

    def run(args) -> int:
        csv = None
        if args.out is not None:
            csv = paths.new_file(paths.out_dir(args.out) / "simulation.csv", replace=True)
            csv.parent.mkdir(parents=True, exist_ok=True)
        simulate(args.db, args.goal, args.model, args.start_demo, args.start_scan, args.steps, args.seed, csv,
                 say=lambda line: print(line, flush=True))
        return 0

    p.set_defaults(func=run)


if __name__ == "__main__":  # pragma: no cover
    sys.exit("use: python -m psl_repro simulate --help")
