"""Recording, verifying, logging and reading back demonstrations (paper, Section 5; docs/world.md).

Logging convention (see :mod:`psl_repro.events`): row ``t`` holds the time, the true pose and
the 20 sectors observed at step t, and the command issued at t (in force until t+1). The
last row is the robot standing in the goal circle with the stick released (zero command).

Seeding: each demonstration's generator comes from the run seed and the demonstration's
identity (behaviour name, repetition), never from the order of recording, so any one of
them can be re-recorded alone with :func:`record_demonstration`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Iterable, Sequence

import numpy as np

from psl_repro import eventlog, seeding
from psl_repro.errors import DemoError
from psl_repro.events import events_from_log
from psl_repro.world.floorplan import Behavior, FloorPlan
from psl_repro.world.geometry import point_segment_distance, shared_stretch
from psl_repro.world.kinematics import DT
from psl_repro.world.robot import World
from psl_repro.demos.teleop import START_DELAY_MEAN, Teleoperator, draw_style, jittered_start

DURATION_RANGE = (15.0, 35.0)  # s, a verified demonstration lasts this long (paper, Section 5)
MAX_STEPS = 1200  # a demonstration still driving after 60 s has failed
STILL_AT_END = 0.9  # s the robot must stand still in the goal circle at the end
PER_BEHAVIOR = 4


@dataclass(frozen=True, eq=False)
class Demo:
    demo_id: int
    behavior: str
    context: str
    seed: int | None  # None: imported
    verified: bool | None  # None: not checked (imported without a way to check)
    duration_s: float
    step: np.ndarray = field(repr=False)
    t: np.ndarray = field(repr=False)
    x: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    theta: np.ndarray = field(repr=False)
    u_lin: np.ndarray = field(repr=False)
    u_ang: np.ndarray = field(repr=False)
    laser: np.ndarray = field(repr=False)  # (T, 20), float32 precision as in the log
    map_id: str | None = None
    origin: str = "simulated"
    repetition: int | None = None
    collisions: int = 0  # control steps with a contact (not logged; verified demos have 0)

    @property
    def n_steps(self) -> int:
        return len(self.step)

    @property
    def path(self) -> np.ndarray:
        return np.column_stack([self.x, self.y])

    @property
    def events(self) -> np.ndarray:
        """PSL events (T, 22) in :mod:`psl_repro.events` order."""
        return events_from_log(self.u_lin, self.u_ang, self.laser)

    def columns(self) -> dict[str, np.ndarray]:
        """The demo_events columns of this demonstration."""
        return {"demo_id": np.full(self.n_steps, self.demo_id, dtype=np.int32),
                "step": self.step.astype(np.int32), "t": self.t, "x": self.x, "y": self.y,
                "theta": self.theta, "u_lin": self.u_lin, "u_ang": self.u_ang, "laser": self.laser}


# -- seeding ------------------------------------------------------------------------------
def demo_seed(run_seed: int, behavior: str, repetition: int) -> int:
    """The demonstration's own seed (63 bits), from the run seed and its identity."""
    if isinstance(run_seed, bool) or not isinstance(run_seed, (int, np.integer)) or run_seed < 0:
        raise DemoError(f"seed must be a non-negative integer, got {run_seed!r}")
    return seeding.demo_seed(run_seed, behavior, repetition)


def _generators(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    return seeding.generators(seed, 2)


# -- recording ----------------------------------------------------------------------------
def drive(plan: FloorPlan, behavior: Behavior, seed: int, laser_noise: float = 0.01,
          max_steps: int = MAX_STEPS, standing: float = START_DELAY_MEAN) -> dict:
    """Run the teleoperator once from its jittered start; returns the recorded columns.
    ``standing``: the mean standing start (s; ``teleop.draw_style``)."""
    rng_drive, rng_laser = _generators(seed)
    style = draw_style(rng_drive, standing)
    pose0 = jittered_start(plan, behavior.start, rng_drive)
    world = World(plan, laser_noise=laser_noise)
    obs = world.reset(pose0, rng_laser)
    driver = Teleoperator(plan, behavior, style, rng_drive)
    rows: dict[str, list] = {k: [] for k in ("x", "y", "theta", "u_lin", "u_ang", "laser")}
    collisions, first_collision = 0, None
    for step in range(max_steps):
        pose = world.pose
        u_lin, u_ang = driver.act(pose, world.v)
        for k, v in zip(("x", "y", "theta", "u_lin", "u_ang"), (*pose, u_lin, u_ang)):
            rows[k].append(v)
        rows["laser"].append(obs)
        if driver.done:
            break
        res = world.step((u_lin, u_ang))
        obs = res.obs
        if res.collided:
            collisions += 1
            if first_collision is None:
                first_collision = (step + 1, res.pose)
    T = len(rows["x"])
    cols = {k: np.asarray(v, dtype=float) for k, v in rows.items() if k != "laser"}
    cols["laser"] = np.asarray(rows["laser"], dtype=np.float32).astype(float).reshape(T, -1)
    cols["step"] = np.arange(T, dtype=np.int64)
    cols["t"] = np.round(cols["step"] * DT, 9)
    return {"columns": cols, "style": style, "collisions": collisions, "first_collision": first_collision,
            "finished": driver.done}


def verify(plan: FloorPlan, behavior: Behavior, cols: dict, collisions: int = 0,
           first_collision=None, finished: bool = True,
           durations: tuple[float, float] | None = DURATION_RANGE) -> list[str]:
    """Problems with a recorded demonstration (empty list: verified). ``durations=None`` leaves
    out the paper's 15-35 s window (a novel drive: it must only reach its goal and stand still)."""
    problems = []
    gx, gy, gr = plan.goal_circle(behavior.goal)
    x, y, t = cols["x"], cols["y"], cols["t"]
    if collisions:
        step, pose = first_collision
        d = point_segment_distance(np.array([pose[:2]]), plan.segments)[0]
        j = int(np.argmin(d))
        problems.append(f"collided {collisions}x, first at t={step * DT:.2f} s near ({pose[0]:.2f}, {pose[1]:.2f}), "
                        f"touching {plan.segment_owner[j]}")
    if not finished:
        problems.append(f"still driving after {t[-1]:.1f} s")
    inside = np.hypot(x - gx, y - gy) <= gr
    if not inside[-1]:
        problems.append(f"ended at ({x[-1]:.2f}, {y[-1]:.2f}), outside the {behavior.goal!r} circle")
    else:
        n_still = int(round(STILL_AT_END / DT))
        tail = slice(max(0, len(x) - n_still), len(x))
        if (len(x) < n_still or not inside[tail].all()
                or np.hypot(np.ptp(x[tail]), np.ptp(y[tail])) > 0.01):
            problems.append(f"did not stand still in the goal circle for {STILL_AT_END:.1f} s at the end")
    if durations is not None:
        lo, hi = durations
        if not (lo <= t[-1] <= hi):
            problems.append(f"lasted {t[-1]:.1f} s, outside {lo:g}-{hi:g} s")
    return problems


def record_demonstration(plan: FloorPlan, behavior: Behavior | str, repetition: int, seed: int,
                         demo_id: int | None = None, laser_noise: float = 0.01, check: bool = True,
                         standing: float = START_DELAY_MEAN) -> Demo:
    """Record and verify one demonstration; ``seed`` is the run seed.

    A demonstration that fails verification raises :class:`DemoError` naming it (with
    ``check=False`` it is returned with ``verified=False`` instead, for diagnosis).
    """
    b = plan.behavior(behavior) if isinstance(behavior, str) else behavior
    seed_d = demo_seed(seed, b.name, repetition)
    if demo_id is None:
        demo_id = 1 + plan.behavior_names.index(b.name) * PER_BEHAVIOR + int(repetition)
    d, problems = _record(plan, b, seed_d, int(demo_id), laser_noise, DURATION_RANGE, "simulated", int(repetition),
                          standing)
    if problems and check:
        raise DemoError(f"demonstration {demo_id} ({b.name}, repetition {repetition}, seed {seed_d}) "
                        f"failed verification: {'; '.join(problems)}")
    return d


def drive_route(plan: FloorPlan, route: Behavior, seed: int, laser_noise: float = 0.01) -> tuple[Demo, list[str]]:
    """The teleoperator's drive along a novel route (floorplan.Route, docs/recognition.md), recorded
    as a demonstration is (``drive``; seed ``seeding.novel_drive_seed(seed, route.name)``, ``seed``
    the run seed) and checked as one (``verify``) but without the 15-35 s window: the problems
    (empty: it reached its goal). The Demo is not logged (demo_id 0, origin "novel_teleop")."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise DemoError(f"seed must be a non-negative integer, got {seed!r}")
    return _record(plan, route, seeding.novel_drive_seed(seed, route.name), 0, laser_noise, None, "novel_teleop", None)


def _record(plan: FloorPlan, b: Behavior, seed: int, demo_id: int, laser_noise: float, durations,
            origin: str, repetition: int | None, standing: float = START_DELAY_MEAN) -> tuple[Demo, list[str]]:
    """One drive of ``b`` from its own ``seed``, as a Demo, and its verification problems."""
    out = drive(plan, b, seed, laser_noise=laser_noise, standing=standing)
    if durations is not None and standing != START_DELAY_MEAN:  # the window is the drive's; a longer stand is extra
        durations = tuple(v + standing - START_DELAY_MEAN for v in durations)
    cols = out["columns"]
    problems = verify(plan, b, cols, out["collisions"], out["first_collision"], out["finished"], durations=durations)
    return Demo(demo_id=demo_id, behavior=b.name, context=b.context, seed=seed, verified=not problems,
                duration_s=float(cols["t"][-1]), step=cols["step"], t=cols["t"], x=cols["x"], y=cols["y"],
                theta=cols["theta"], u_lin=cols["u_lin"], u_ang=cols["u_ang"], laser=cols["laser"],
                map_id=plan.map_id, origin=origin, repetition=repetition, collisions=out["collisions"]), problems


def record_demonstrations(plan: FloorPlan, seed: int = 0, per_behavior: int = PER_BEHAVIOR,
                          laser_noise: float = 0.01, progress: Callable[[Demo], None] | None = None,
                          standing: float = START_DELAY_MEAN) -> list[Demo]:
    """``per_behavior`` verified demonstrations of every behaviour, ids 1.. in plan order;
    ``standing``: the teleoperator's mean standing start (s)."""
    if per_behavior < 1:
        raise DemoError(f"per_behavior must be >= 1, got {per_behavior}")
    demos = []
    for bi, b in enumerate(plan.behaviors):
        for rep in range(per_behavior):
            d = record_demonstration(plan, b, rep, seed, demo_id=1 + bi * per_behavior + rep,
                                     laser_noise=laser_noise, standing=standing)
            demos.append(d)
            if progress is not None:
                progress(d)
    return demos


# -- the log ------------------------------------------------------------------------------
def write_demos(con, plan: FloorPlan | None, demos: Sequence[Demo]) -> None:
    """Write the map (if given and new), the demos rows and their events in one transaction."""
    if not demos:
        raise DemoError("no demonstrations to write")
    with eventlog.transaction(con):
        if plan is not None:
            known = con.execute("SELECT count(*) FROM maps WHERE map_id = ?", [plan.map_id]).fetchall()[0][0]
            if not known:
                eventlog.append(con, "maps", {"map_id": [plan.map_id], "name": [plan.name], "source": [plan.source]})
        eventlog.append(con, "demos", {
            "demo_id": np.array([d.demo_id for d in demos], dtype=np.int32),
            "behavior": [d.behavior for d in demos],
            "context": [d.context for d in demos],
            "seed": [d.seed for d in demos],
            "n_steps": np.array([d.n_steps for d in demos], dtype=np.int32),
            "duration_s": np.array([d.duration_s for d in demos], dtype=float),
            "verified": [d.verified for d in demos],
            "map_id": [d.map_id for d in demos],
            "origin": [d.origin for d in demos],
        })
        cols = [d.columns() for d in demos]
        eventlog.append(con, "demo_events", {k: np.concatenate([c[k] for c in cols]) for k in cols[0]})


def count_demos(con) -> int:
    return int(con.execute("SELECT count(*) FROM demos").fetchall()[0][0])


def load_demos(con, demo_ids: Iterable[int] | None = None) -> list[Demo]:
    """Every demonstration in the log (or those in ``demo_ids``), ordered by demo_id."""
    meta = con.execute("SELECT demo_id, behavior, context, seed, duration_s, verified, map_id, origin "
                       "FROM demos ORDER BY demo_id").fetchall()
    wanted = None if demo_ids is None else {int(i) for i in demo_ids}
    ev = con.sql("SELECT demo_id, step, t, x, y, theta, u_lin, u_ang, laser FROM demo_events "
                 "ORDER BY demo_id, step").to_arrow_table()
    ids = ev.column("demo_id").to_numpy()
    cols = {k: ev.column(k).to_numpy(zero_copy_only=False).astype(float)
            for k in ("t", "x", "y", "theta", "u_lin", "u_ang")}
    cols["step"] = ev.column("step").to_numpy().astype(np.int64)
    lz = ev.column("laser").combine_chunks()
    laser = lz.flatten().to_numpy(zero_copy_only=False).astype(float).reshape(len(ids), -1) if len(ids) else \
        np.zeros((0, 20))
    bounds = np.searchsorted(ids, [m[0] for m in meta], side="left"), np.searchsorted(ids, [m[0] for m in meta],
                                                                                         side="right")
    out = []
    for (demo_id, behavior, context, seed, duration, verified, map_id, origin), lo, hi in zip(meta, *bounds):
        if wanted is not None and demo_id not in wanted:
            continue
        sl = slice(int(lo), int(hi))
        out.append(Demo(demo_id=int(demo_id), behavior=behavior, context=context or behavior,
                        seed=int(seed) if seed is not None else None, verified=verified,
                        duration_s=float(duration) if duration is not None else float("nan"),
                        step=cols["step"][sl], t=cols["t"][sl], x=cols["x"][sl], y=cols["y"][sl],
                        theta=cols["theta"][sl], u_lin=cols["u_lin"][sl], u_ang=cols["u_ang"][sl],
                        laser=laser[sl], map_id=map_id, origin=origin or "simulated"))
    return out


def behavior_overlaps(demos: Sequence[Demo], tol: float = 0.3) -> dict[tuple[str, str], tuple[float, float]]:
    """For each pair of behaviours: (smallest, median) over demo pairs of the longest shared
    stretch with a similar heading (:func:`psl_repro.world.geometry.shared_stretch`), in metres."""
    by: dict[str, list[Demo]] = {}
    for d in demos:
        by.setdefault(d.behavior, []).append(d)
    names = list(by)
    out = {}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            vals = [min(shared_stretch(da.path, db.path, tol), shared_stretch(db.path, da.path, tol))
                    for da in by[a] for db in by[b]]
            out[(a, b)] = (float(min(vals)), float(np.median(vals)))
    return out


def demo_training_set(demos: Sequence[Demo]) -> list[tuple[str, np.ndarray]]:
    """PSL training pairs (context, events (T, 22)), one per demonstration, in demo order."""
    return [(d.context, d.events) for d in demos]


def route_spread(plan: FloorPlan, demos: Sequence[Demo], step: float = 0.5, door_clearance: float = 0.7) -> dict:
    """How far apart a behaviour's demonstrations run, measured across its route.

    Stations every ``step`` metres along the route (not within 1 m of its ends). At each, the
    signed sideways offset of every demonstration (its path point nearest to the station's
    normal line) is taken; the spread is the largest minus the smallest. Per behaviour: the
    median and 90th percentile of the spread over stations, the median at stations narrower
    than ``door_clearance`` (doorways), and the number of stations.
    """
    from psl_repro.world import geometry as geo

    out = {}
    for b in plan.behaviors:
        paths = [d.path for d in demos if d.behavior == b.name]
        if len(paths) < 2:
            continue
        pts, heading = geo.resample_path(np.asarray(b.route, float), 0.05)
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        idx = [i for i in range(len(pts)) if 1.0 <= s[i] <= s[-1] - 1.0][:: max(1, int(round(step / 0.05)))]
        spreads, doors = [], []
        for i in idx:
            t = np.array([np.cos(heading[i]), np.sin(heading[i])])
            n = np.array([-t[1], t[0]])
            offs = []
            for p in paths:
                rel = p - pts[i]
                along, across = rel @ t, rel @ n
                near = np.abs(along) < 0.1
                if near.any():
                    offs.append(across[near][np.argmin(np.abs(across[near]))])
            if len(offs) >= 2:
                spreads.append(max(offs) - min(offs))
                if plan.clearance(pts[i][None])[0] < door_clearance:
                    doors.append(spreads[-1])
        if spreads:
            out[b.name] = {"median": float(np.median(spreads)), "p90": float(np.percentile(spreads, 90)),
                           "doors": float(np.median(doors)) if doors else float("nan"), "stations": len(spreads)}
    return out
