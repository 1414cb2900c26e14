"""The demonstrations (and overt trials) as Minari datasets, written and read locally (docs/gymnasium.md).

``export --db LOG --format minari --out DIR`` writes the datasets under the datasets root DIR
(``MINARI_DATASETS_PATH=DIR``; nothing is fetched or uploaded):

- ``psl_repro/demos-v0``: one episode per demonstration;
- ``psl_repro/trials-v0`` (``--trials``): one episode per overt trial.

An episode of T logged steps has the T scans as ``observations`` (T, 20), the T-1 executed
commands as ``actions`` (T-1, 2) = (u_lin, u_ang), ``rewards`` 1.0 at the step whose pose
first enters the goal's circle, ``terminations`` True at the last step when it ends in the
goal (a demonstration standing still in it; a trial ended by the goal rule), else
``truncations``. ``infos`` hold every logged row (T entries): ``x``, ``y``, ``theta``, ``t``,
``step`` and the command issued at each row, ``u_lin``, ``u_ang`` (the last row's too, which
no step executes), so ``import-demos DIR`` gives back the same ``demo_events``. Each
episode's metadata has the ``demos`` (or ``trials``) row and the reset ``options`` (start,
goal, pose; a trial's ``trial_seed``) that drive ``psl_repro/Apartment-v0`` from the same
start; the dataset's metadata keeps the floor plan (``psl_repro_map``).
"""

from __future__ import annotations

import json
import os
import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from psl_repro import eventlog
from psl_repro.errors import DemoError, UsageError
from psl_repro.events import N_SECTORS
from psl_repro.world.kinematics import DT

DEMOS_ID = "psl_repro/demos-v0"
TRIALS_ID = "psl_repro/trials-v0"
DATA_FORMAT = "arrow"  # pyarrow is a core dependency already (h5py would be another)
INFO_COLUMNS = ("x", "y", "theta", "t", "step", "u_lin", "u_ang")
DEMO_META = ("demo_id", "behavior", "context", "seed", "n_steps", "duration_s", "verified", "map_id", "origin")
TRIAL_META = ("trial_id", "condition", "start_area", "goal_area", "context", "mode", "repetition", "seed", "outcome",
              "reached_goal", "goal_time_s", "n_steps", "end_reason", "n_collisions", "fallback_steps")


def _minari():
    from psl_repro.envs import require

    require("gymnasium", "Minari datasets")
    return require("minari", "Minari datasets")


@contextmanager
def _datasets_root(root: Path):
    """Minari finds local datasets through MINARI_DATASETS_PATH; point it at ``root`` meanwhile."""
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(Path(root).resolve())  # Minari 0.5.4 doubles a relative root
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def _env_spec(plan):
    from gymnasium.envs.registration import EnvSpec

    from psl_repro.envs import ENV_ID

    return EnvSpec(id=ENV_ID, entry_point="psl_repro.envs.apartment:ApartmentEnv",
                   kwargs={"map_source": plan.source, "map_name": plan.name})


def _first_entry(x, y, circle) -> int | None:
    """Index of the first row inside ``circle`` (cx, cy, r), or None (NaN poses are outside)."""
    cx, cy, r = circle
    with np.errstate(invalid="ignore"):
        inside = np.flatnonzero((np.asarray(x) - cx) ** 2 + (np.asarray(y) - cy) ** 2 <= r * r)
    return int(inside[0]) if inside.size else None


def _episode(minari, k: int, laser, u_lin, u_ang, infos: dict, circle, goal_end: bool, options: dict):
    T = len(laser)
    rewards = np.zeros(T - 1)
    entry = _first_entry(infos["x"], infos["y"], circle)
    if entry is not None and entry > 0:
        rewards[entry - 1] = 1.0  # the step that led into the circle
    term = np.zeros(T - 1, dtype=bool)
    trunc = np.zeros(T - 1, dtype=bool)
    (term if goal_end else trunc)[-1] = True
    return minari.data_collector.EpisodeBuffer(
        id=k, options=options, observations=np.asarray(laser, dtype=np.float64),
        actions=np.column_stack([u_lin[:-1], u_ang[:-1]]).astype(np.float64), rewards=list(rewards),
        terminations=list(term), truncations=list(trunc),
        # plain lists: Minari 0.5.4's Arrow storage cannot read back a 1-D numpy info (its shape is empty)
        infos={k: np.asarray(v).tolist() for k, v in infos.items()})


def _plain(v):
    if isinstance(v, np.generic):
        return v.item()
    if hasattr(v, "isoformat"):
        return v.isoformat()
    return v


def _write(minari, root: Path, dataset_id: str, plan, episodes, metas, description: str, algorithm: str):
    from psl_repro.envs.apartment import observation_space, action_space

    with _datasets_root(root), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Minari's advice on author, permalink and eval env
        ds = minari.create_dataset_from_buffers(
            dataset_id, episodes, env=_env_spec(plan), observation_space=observation_space(),
            action_space=action_space(), algorithm_name=algorithm, author="psl_repro", description=description,
            data_format=DATA_FORMAT, requirements=["psl_repro[gymnasium]"])
        ds.storage.update_episode_metadata(metas, range(len(metas)))
        ds.storage.update_metadata({"psl_repro_map": {"name": plan.name, "map_id": plan.map_id, "source": plan.source}})
    return root / dataset_id


def export_minari(db: str | Path, out: str | Path, trials: bool = False, say=print) -> list[Path]:
    """Write a log's demonstrations (and with ``trials`` its overt trials) as Minari datasets
    under the datasets root ``out``; returns the dataset folders. Whole or not at all."""
    import shutil
    import tempfile

    from psl_repro.demos.record import load_demos
    from psl_repro.world.floorplan import load_map_from_source

    minari = _minari()
    out = Path(out)
    for ds_id in (DEMOS_ID,) + ((TRIALS_ID,) if trials else ()):
        if (out / ds_id).exists():
            raise UsageError(f"--out {out}: already holds the dataset {ds_id}; choose another --out")
    con = eventlog.open_log(Path(db), read_only=True)
    try:
        maps = con.execute("SELECT name, source FROM maps").fetchall()
        if len(maps) != 1:
            raise UsageError(f"{db}: expected one floor plan in the log, found {len(maps)}")
        plan = load_map_from_source(maps[0][1], maps[0][0])
        demos = load_demos(con)
        demo_rows = {r[0]: dict(zip(DEMO_META, r)) for r in
                     con.execute(f"SELECT {', '.join(DEMO_META)} FROM demos ORDER BY demo_id").fetchall()}
        trial_rows = con.execute(f"SELECT {', '.join(TRIAL_META)} FROM trials WHERE mode = 'overt' "
                                 "ORDER BY trial_id").fetchall() if trials else []
        if trials and not trial_rows:
            raise UsageError(f"{db}: holds no overt trials to export (--trials)")
        events = con.sql("SELECT trial_id, step, t, x, y, theta, u_lin, u_ang, laser FROM trial_events "
                         "WHERE trial_id IN (SELECT trial_id FROM trials WHERE mode = 'overt') "
                         "ORDER BY trial_id, step").to_arrow_table() if trials else None
    finally:
        con.close()
    if not demos:
        raise UsageError(f"{db}: holds no demonstrations to export")
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".minari-", dir=out))
    try:
        written = []
        eps, metas = [], []
        for k, d in enumerate(demos):
            if d.n_steps < 2:
                raise UsageError(f"{db}: demo {d.demo_id} has {d.n_steps} step(s); an episode needs 2")
            b = plan.behavior(d.behavior) if d.behavior in plan.behavior_names else None
            circle = plan.goal_circle(b.goal) if b is not None else (np.nan, np.nan, 0.0)
            infos = {"x": d.x, "y": d.y, "theta": d.theta, "t": d.t, "step": d.step.astype(np.int64),
                     "u_lin": d.u_lin, "u_ang": d.u_ang}
            pose0 = [float(d.x[0]), float(d.y[0]), float(d.theta[0])]
            options = {"start": b.start, "goal": b.goal} if b is not None else {}
            if np.isfinite(pose0).all():
                options["pose"] = pose0
            ends_in_goal = _first_entry(d.x[-1:], d.y[-1:], circle) is not None
            eps.append(_episode(minari, k, d.laser, d.u_lin, d.u_ang, infos, circle, ends_in_goal, options))
            metas.append({k2: _plain(v) for k2, v in demo_rows[d.demo_id].items()})
        _write(minari, tmp, DEMOS_ID, plan, eps, metas,
               f"{len(demos)} demonstrations of {plan.name!r} from {Path(db).name} (psl_repro, docs/gymnasium.md)",
               "psl_repro teleoperator" if all(d.origin == "simulated" for d in demos) else "demonstrations")
        written.append(DEMOS_ID)
        if trials:
            ids = events.column("trial_id").to_numpy()
            cols = {c: events.column(c).to_numpy(zero_copy_only=False) for c in INFO_COLUMNS}
            lz = events.column("laser").combine_chunks()
            laser = lz.flatten().to_numpy(zero_copy_only=False).astype(float).reshape(len(ids), N_SECTORS)
            eps, metas = [], []
            for k, row in enumerate(trial_rows):
                r = dict(zip(TRIAL_META, row))
                sl = slice(int(np.searchsorted(ids, r["trial_id"])), int(np.searchsorted(ids, r["trial_id"], "right")))
                if sl.stop - sl.start < 2:
                    continue
                infos = {c: cols[c][sl].astype(np.int64 if c == "step" else float) for c in INFO_COLUMNS}
                options = {"start": r["start_area"], "goal": r["goal_area"], "trial_seed": int(r["seed"])}
                eps.append(_episode(minari, len(eps), laser[sl], infos["u_lin"], infos["u_ang"], infos,
                                    plan.goal_circle(r["goal_area"]), r["end_reason"] == "goal", options))
                metas.append({k2: _plain(v) for k2, v in r.items()})
            _write(minari, tmp, TRIALS_ID, plan, eps, metas,
                   f"{len(eps)} overt trials of {plan.name!r} from {Path(db).name} (psl_repro, docs/gymnasium.md)",
                   "psl_repro trials")
            written.append(TRIALS_ID)
        paths = []
        for ds_id in written:
            (out / ds_id).parent.mkdir(parents=True, exist_ok=True)
            os.replace(tmp / ds_id, out / ds_id)
            paths.append(out / ds_id)
            say(f"{ds_id}: {out / ds_id}")
        return paths
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def find_dataset(path: str | Path, dataset_id: str = DEMOS_ID) -> Path:
    """The ``data`` folder of a Minari dataset: ``path`` itself, its ``data``, or ``dataset_id``
    under a datasets root ``path``."""
    p = Path(path)
    for cand in (p, p / "data", p / dataset_id / "data"):
        if (cand / "metadata.json").is_file():
            return cand
    raise DemoError(f"{path}: is a folder but not a Minari dataset (no metadata.json in it, in {p / 'data'} or in "
                    f"{p / dataset_id / 'data'}); give a .csv or .parquet file or a Minari dataset folder")


def read_minari(path: str | Path, plan=None):
    """The demonstrations of a Minari dataset written by :func:`export_minari` (or shaped like
    it: the scans as observations, the poses and commands in the infos), validated as the CSV
    import validates them (``demos.importer``). Returns (demos, plan): ``plan`` as given,
    else the dataset's own floor plan (None if it keeps none)."""
    import pandas as pd

    from psl_repro.demos.importer import LASER_COLUMNS, demos_from_table
    from psl_repro.world.floorplan import load_map_from_source

    data = find_dataset(path)
    minari = _minari()
    try:
        ds = minari.MinariDataset(data.resolve())
        meta = json.loads((data / "metadata.json").read_text(encoding="utf-8"))
        episodes = list(ds.iterate_episodes())
        ep_meta = list(ds.storage.get_episode_metadata([e.id for e in episodes]))
    except Exception as exc:  # Minari and Arrow raise many types; report one line
        first = str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__
        raise DemoError(f"{path}: cannot read as a Minari dataset ({first})") from None
    if plan is None and "psl_repro_map" in meta:
        m = meta["psl_repro_map"]
        plan = load_map_from_source(m["source"], m["name"])
    frames = []
    for ep, em in zip(episodes, ep_meta):
        where = f"{path}: episode {ep.id}"
        obs = np.asarray(ep.observations, dtype=float)
        if obs.ndim != 2 or obs.shape[1] != N_SECTORS:
            raise DemoError(f"{where}: observations of shape {obs.shape}; expected (T, {N_SECTORS}) laser sectors")
        T = len(obs)
        info = ep.infos or {}
        missing = [c for c in ("u_lin", "u_ang") if c not in info]
        acts = np.asarray(ep.actions, dtype=float).reshape(-1, 2) if missing else None
        cols = {}
        for c in INFO_COLUMNS:
            if c in info:
                v = np.asarray(info[c]).reshape(-1)
                if len(v) != T:
                    raise DemoError(f"{where}: infos[{c!r}] has {len(v)} entries for {T} observations")
                cols[c] = v
        if acts is not None:  # no commands in the infos: the actions, and the stick released at the end
            cols["u_lin"] = np.append(acts[:, 0], 0.0)
            cols["u_ang"] = np.append(acts[:, 1], 0.0)
        cols.setdefault("step", np.arange(T))
        cols.setdefault("t", np.arange(T) * DT)
        behavior = em.get("behavior")
        if behavior is None:
            raise DemoError(f"{where}: its metadata names no behavior")
        f = pd.DataFrame({"demo_id": em.get("demo_id", ep.id + 1), "behavior": behavior, **cols})
        if em.get("context") is not None:
            f["context"] = em["context"]
        for i, c in enumerate(LASER_COLUMNS):
            f[c] = obs[:, i]
        frames.append(f)
    if not frames:
        raise DemoError(f"{path}: the dataset holds no episodes")
    return demos_from_table(pd.concat(frames, ignore_index=True), path, plan), plan
