"""``python -m psl_repro bench env``: a step of ``psl_repro/Apartment-v0`` beside the World step under it.

Target: an env step (unwrapped: the World step, the drive, the goal rule, the room and the
info dict) <= 150 µs on the project's 2-core machine, near the trial runner's world step.
The commands are a recorded demonstration's (its first behaviour, seed ``seed``), replayed
from its start pose, so the robot drives a real route, doors and turns included.
"""

from __future__ import annotations

import numpy as np

from psl_repro.benches import describe_us, target, timings_us

#: µs, median of one ApartmentEnv.step, on the project's 2-core machine (issue 35)
ENV_STEP_TARGET_US = 150.0


def run(seed: int = 0, quick: bool = True, part=print) -> None:
    try:
        import gymnasium as gym
    except ImportError:
        print('skipped: gymnasium is not installed (pip install "psl_repro[gymnasium]")')
        return
    import psl_repro.envs  # noqa: F401 (registers psl_repro/Apartment-v0)
    from psl_repro.demos.record import record_demonstration
    from psl_repro.envs.apartment import ApartmentEnv
    from psl_repro.world.floorplan import load_map
    from psl_repro.world.robot import World

    plan = load_map()
    part("a demonstration to replay")
    b = plan.behaviors[0]
    d = record_demonstration(plan, b, 0, seed)
    u = np.column_stack([d.u_lin, d.u_ang])[:-1]
    pose0 = (float(d.x[0]), float(d.y[0]), float(d.theta[0]))
    options = {"start": b.start, "goal": b.goal, "pose": pose0}
    rounds = 1 if quick else 5
    n = len(u)

    part("env steps (unwrapped)")
    env = ApartmentEnv(plan, end="never")

    def env_step(i: int):
        if i % n == 0:
            env.reset(seed=seed, options=options)
        env.step(u[i % n])

    t_env = timings_us(env_step, rounds * n, warmup=0)
    print(f"ApartmentEnv.step ({b.name}, {n} steps x {rounds})   {describe_us(t_env)}   "
          f"{target(float(np.median(t_env)), ENV_STEP_TARGET_US)}")

    part("env steps through gymnasium.make (order and passive checkers)")
    wrapped = gym.make("psl_repro/Apartment-v0", end="never")

    def wrapped_step(i: int):
        if i % n == 0:
            wrapped.reset(seed=seed, options=options)
        wrapped.step(u[i % n])

    t_wrap = timings_us(wrapped_step, rounds * n, warmup=0)
    print(f"gymnasium.make(...).step                    {describe_us(t_wrap)}")

    part("the World step under it")
    world = World(plan)

    def world_step(i: int):
        if i % n == 0:
            world.reset(pose0, np.random.default_rng(seed))
        world.step(u[i % n])

    t_world = timings_us(world_step, rounds * n, warmup=0)
    print(f"World.step (the trial runner's)             {describe_us(t_world)}")
    print(f"env step / World step: {np.median(t_env) / np.median(t_world):.2f}x "
          f"(+{np.median(t_env) - np.median(t_world):.1f} µs: drive, goal rule, room, info)")
