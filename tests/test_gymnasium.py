"""Issue 35: the apartment as a Gymnasium env, the demonstrations as a Minari dataset, any policy
judged like PSL (docs/gymnasium.md). End-to-end on the quick run's log through the real CLI."""

from __future__ import annotations

import re
import shutil
import sys
from pathlib import Path

import duckdb
import numpy as np
import pytest

from tests.conftest import ROOT, cli

gym = pytest.importorskip("gymnasium")
pytest.importorskip("minari")

import psl_repro.envs  # noqa: E402 (registers the env)
from psl_repro.envs import ENV_ID, PSLPolicy, evaluate  # noqa: E402
from psl_repro.envs.apartment import ApartmentEnv, RoomIndex  # noqa: E402

TRIAL_COLUMNS = ("trial_id, condition, mode, repetition, seed, outcome, reached_goal, goal_time_s, n_steps, end_reason, "
                 "sensory_goal, sensory_outcome, sensory_time_s, place_goal, place_outcome, place_time_s, start_x, "
                 "start_y, start_theta, n_collisions, fallback_steps, lambda_mode")


def rows(db: Path, sql: str) -> list:
    con = duckdb.connect(str(db), read_only=True)
    try:
        return con.execute(sql).fetchall()
    finally:
        con.close()


@pytest.fixture(scope="module")
def datasets(tmp_path_factory, quick_log) -> Path:
    root = tmp_path_factory.mktemp("minari") / "datasets"
    cli("export", "--db", quick_log, "--format", "minari", "--out", root, "--trials")
    return root


# ---------------------------------------------------------------- the environment
def test_check_env_passes_and_the_spaces_are_the_runners():
    from gymnasium.utils.env_checker import check_env

    env = gym.make(ENV_ID)
    check_env(env.unwrapped)
    assert env.observation_space.shape == (20,) and env.observation_space.high.max() == 16.0
    assert tuple(env.action_space.high) == (1.0, 1.5) and tuple(env.action_space.low) == (-1.0, -1.5)
    assert env.metadata["render_fps"] == 20


def test_seeding_repeats_an_episode_and_options_are_checked():
    env = ApartmentEnv()
    a = [env.reset(seed=7)] + [env.step([0.4, 0.3]) for _ in range(5)]
    b = [env.reset(seed=7)] + [env.step([0.4, 0.3]) for _ in range(5)]
    assert np.array_equal(a[0][0], b[0][0]) and a[0][1]["trial_seed"] == b[0][1]["trial_seed"]
    assert all(np.array_equal(x[0], y[0]) for x, y in zip(a[1:], b[1:]))
    other, info = env.reset(seed=8)
    assert info["trial_seed"] != a[0][1]["trial_seed"]
    obs, info = env.reset(options={"start": "bed", "goal": "kitchen", "pose": (-3.0, 4.0, 0.0)})
    assert tuple(info["pose"]) == (-3.0, 4.0, 0.0) and info["context"] == "ToKitchen" and info["room"] == "bedroom"
    for bad, match in [({"start": "sofa"}, "not a start area"), ({"goal": "bed"}, "not a goal area"),
                       ({"trial_seed": -1}, "trial_seed"), ({"speed": 1}, "unknown reset option")]:
        with pytest.raises(ValueError, match=match):
            env.reset(options=bad)


def test_demonstrations_replayed_through_the_env_end_on_their_recorded_poses(default_plan, default_demos):
    env = ApartmentEnv(default_plan, end="never")
    for d in [d for d in default_demos if d.demo_id in (1, 5, 9)]:  # one per behaviour
        b = default_plan.behavior(d.behavior)
        env.reset(options={"start": b.start, "goal": b.goal, "pose": (d.x[0], d.y[0], d.theta[0])})
        touched = False
        for u in zip(d.u_lin[:-1], d.u_ang[:-1]):
            obs, reward, terminated, truncated, info = env.step(np.array(u))
            touched |= info["collided"]
        assert not touched and not terminated and not truncated
        assert np.hypot(info["pose"][0] - d.x[-1], info["pose"][1] - d.y[-1]) < 0.01, d.demo_id


def test_a_trials_commands_and_seed_give_back_its_scans_and_poses(quick_log):
    (tid, seed, start, goal, n, outcome), = rows(quick_log, "SELECT trial_id, seed, start_area, goal_area, n_steps, "
                                                 "outcome FROM trials WHERE mode = 'overt' AND end_reason = 'goal' "
                                                 "AND outcome = 'correct' ORDER BY trial_id LIMIT 1")
    ev = rows(quick_log, f"SELECT u_lin, u_ang, x, y, theta, laser FROM trial_events WHERE trial_id = {tid} ORDER BY step")
    env = ApartmentEnv(end="trial")
    obs, info = env.reset(options={"start": start, "goal": goal, "trial_seed": seed})
    assert np.array_equal(obs.astype(np.float32), np.asarray(ev[0][5], np.float32))
    rewards = 0.0
    for k in range(n - 1):
        obs, reward, terminated, truncated, info = env.step(np.array(ev[k][:2]))
        rewards += reward
        assert tuple(info["pose"]) == tuple(ev[k + 1][2:5]) and np.array_equal(obs.astype(np.float32),
                                                                            np.asarray(ev[k + 1][5], np.float32))
        assert terminated == (k == n - 2)
    assert rewards == 1.0 and info["reached"] == goal
    env = ApartmentEnv(end="goal")  # terminated at the entry into the circle, 40 steps earlier
    env.reset(options={"start": start, "goal": goal, "trial_seed": seed})
    for k in range(n - 1):
        obs, reward, terminated, truncated, info = env.step(np.array(ev[k][:2]))
        if terminated:
            break
    assert reward == 1.0 and info["goal_step"] == info["step"] == n - 1 - 40


def test_render_draws_the_plan_and_the_room_index_is_room_of(default_plan):
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8 and len(np.unique(frame[..., 2])) > 3
    rng = np.random.default_rng(0)
    x0, y0, x1, y1 = default_plan.bounds
    pts = np.column_stack([rng.uniform(x0, x1, 2000), rng.uniform(y0, y1, 2000)])
    index = RoomIndex(default_plan)
    assert [index(*p) for p in pts] == list(default_plan.room_of(pts))


# ---------------------------------------------------------------- the datasets
def test_export_then_import_gives_the_same_demo_events(datasets, quick_log, tmp_path):
    out = tmp_path / "imported"
    cli("import-demos", datasets, "--out", out)
    q = "SELECT demo_id, step, t, x, y, theta, u_lin, u_ang, laser FROM demo_events ORDER BY demo_id, step"
    assert rows(out / "log.duckdb", q) == rows(quick_log, q)
    assert rows(out / "log.duckdb", "SELECT source FROM maps") == rows(quick_log, "SELECT source FROM maps")
    line = cli("export", "--db", quick_log, "--out", datasets, check=False)
    assert line.returncode == 2 and "already holds the dataset" in line.stderr


def test_the_trials_dataset_has_episodes_shaped_like_minari_wants(datasets, quick_log):
    import minari

    ds = minari.MinariDataset(datasets / "psl_repro/trials-v0/data")
    n_overt = rows(quick_log, "SELECT count(*) FROM trials WHERE mode = 'overt'")[0][0]
    assert ds.total_episodes == n_overt
    ep = ds[0]
    assert len(ep.observations) == len(ep.actions) + 1 == len(ep.infos["x"])
    assert ep.terminations[-1] or ep.truncations[-1]
    from psl_repro.world.floorplan import load_map

    assert ds.recover_environment().unwrapped.plan.map_id == load_map().map_id


def test_without_minari_the_commands_say_what_to_install(monkeypatch, quick_log, datasets, tmp_path):
    monkeypatch.setitem(sys.modules, "minari", None)
    for args in (["export", "--db", quick_log, "--out", tmp_path / "d"], ["import-demos", datasets, "--out", tmp_path / "i"]):
        r = cli(*args, check=False)
        assert r.returncode == 2 and 'pip install "psl_repro[gymnasium]"' in r.stderr and r.stderr.count("\n") == 1
    assert not (tmp_path / "d").exists() and not (tmp_path / "i").exists()


# ---------------------------------------------------------------- evaluate
def test_psl_through_evaluate_gives_run_alls_overt_trials(quick_run, tmp_path):
    from psl_repro.learners import load_model

    conds = ["storage-kitchen", "bed-tv", "bathroom-elevator"]
    log = evaluate(PSLPolicy(load_model(quick_run / "model.npz")), log=tmp_path / "psl.duckdb", conditions=conds,
                   repetitions=1, seed=0, demos=quick_run / "log.duckdb", say=lambda line: None)
    src = quick_run / "log.duckdb"
    which = "(SELECT trial_id FROM trials WHERE mode = 'overt' AND condition IN ('" + "', '".join(conds) + "'))"
    assert rows(log, f"SELECT {TRIAL_COLUMNS} FROM trials ORDER BY trial_id") == \
        rows(src, f"SELECT {TRIAL_COLUMNS} FROM trials WHERE trial_id IN {which} ORDER BY trial_id")
    for table, key in (("trial_events", "trial_id, step"), ("context_signals", "trial_id, step, context")):
        got = rows(log, f"SELECT * FROM {table} ORDER BY {key}")
        assert got and got == rows(src, f"SELECT * FROM {table} WHERE trial_id IN {which} ORDER BY {key}"), table


def test_evaluate_a_file_policy_through_the_cli_and_analyze_it(quick_log, tmp_path):
    f = tmp_path / "turner.py"
    f.write_text("import numpy as np\n"
                 "def policy(history, context):\n"
                 "    s = history[-1]\n"
                 "    return (0.5, 0.0) if s[8:12].min() > 0.8 else (0.0, 0.8)\n")
    out = tmp_path / "run"
    cli("evaluate", "--policy", f"{f}:policy", "--out", out, "--conditions", "bed-tv", "--repetitions", "2",
        "--demos", quick_log, "--max-steps", "200")
    log = out / "log.duckdb"
    got = rows(log, "SELECT condition, mode, repetition, n_steps, place_outcome, lambda_mode FROM trials ORDER BY trial_id")
    assert [g[:3] for g in got] == [("bed-tv", "overt", 0), ("bed-tv", "overt", 1)]
    assert all(g[3] <= 200 and g[4] is None for g in got)
    from psl_repro.seeding import trial_seed

    seeds = rows(log, "SELECT trial_id, seed FROM trials ORDER BY trial_id")
    assert [s for _, s in seeds] == [trial_seed(0, "bed-tv", "overt", rep) for rep in (0, 1)]  # run-all's
    assert rows(log, "SELECT count(*) FROM context_signals") == [(0,)]
    assert "goal-reach rates" in cli("analyze", "--db", log).stdout
    from psl_repro.explore.data import trial_json

    con = duckdb.connect(str(log), read_only=True)
    try:
        assert trial_json(con, seeds[0][0])
    finally:
        con.close()


def test_a_failing_policy_or_an_unknown_condition_leaves_no_log(quick_log, tmp_path):
    from psl_repro.errors import UsageError

    def breaks(history, context):
        if len(history) > 3:
            raise RuntimeError("policy bug")
        return 0.2, 0.0

    with pytest.raises(RuntimeError, match="policy bug"):
        evaluate(breaks, log=tmp_path / "x.duckdb", conditions="bed-tv", repetitions=1, demos=quick_log,
                 say=lambda line: None)
    with pytest.raises(UsageError, match="unknown condition 'bed-sofa'"):
        evaluate(breaks, log=tmp_path / "x.duckdb", conditions=["bed-sofa"], demos=quick_log, say=lambda line: None)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("policy,message", [("nomodule_xyz:policy", "cannot import"), ("json:nothing", "no attribute"),
                                            ("json", "expected module:callable"), ("json:__doc__", "not callable")])
def test_a_bad_policy_is_one_line_and_writes_nothing(policy, message, tmp_path, quick_log):
    r = cli("evaluate", "--policy", policy, "--out", tmp_path / "o", "--demos", quick_log, check=False)
    assert r.returncode == 2 and message in r.stderr and r.stderr.count("\n") == 1
    assert not (tmp_path / "o").exists()


# ---------------------------------------------------------------- the page's examples
def blocks(text: str, fence: str) -> list[str]:
    return re.findall(rf"^```{fence}\n(.*?)^```", text, re.M | re.S)


def test_the_docs_examples_run(quick_log, tmp_path, monkeypatch):
    text = (ROOT / "docs/gymnasium.md").read_text(encoding="utf-8")
    (tmp_path / "runs/paper-seed0").mkdir(parents=True)
    shutil.copy(quick_log, tmp_path / "runs/paper-seed0/log.duckdb")
    monkeypatch.chdir(tmp_path)
    commands = [" ".join(line.split("#")[0].split()) for b in blocks(text, "bash")
                for line in b.replace("\\\n", " ").splitlines()]
    export = next(c for c in commands if c.startswith("python -m psl_repro export") and "--format minari" in c)
    cli(*export.split()[3:-1])  # without the optional "[--trials]"
    env: dict = {}
    for code in blocks(text, "python"):
        exec(compile(code, "docs/gymnasium.md", "exec"), env)
    assert rows(tmp_path / "runs/bc/log.duckdb", "SELECT count(*) FROM trials") == [(3,)]
    args = next(c for c in commands if c.startswith("python -m psl_repro evaluate")).split()[3:]
    args[args.index("--policy") + 1] = str(ROOT / args[args.index("--policy") + 1])
    cli(*args)
    assert rows(tmp_path / "runs/bc-cli/log.duckdb", "SELECT condition FROM trials") == [("bed-tv",)]
