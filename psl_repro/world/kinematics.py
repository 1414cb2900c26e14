"""The robot's motion model without collisions: an acceleration-limited unicycle.

Convention: the pose at step t+1 is the pose at t advanced by the command u_t issued at t,
over one control step DT = 50 ms split into SUBSTEPS substeps of h = DT / SUBSTEPS. In each
substep the speed controller moves the speeds toward the (clipped) command with bounded
acceleration, and the pose is integrated semi-implicitly (new speeds, old heading):

    v <- v + clip(u_lin - v, -A_LIN h, A_LIN h)
    w <- w + clip(u_ang - w, -A_ANG h, A_ANG h)
    x <- x + v cos(theta) h;  y <- y + v sin(theta) h;  theta <- theta + w h

``psl_repro.world.robot.World`` drives its pymunk body with exactly these updates while it
is free of contacts, so dead reckoning with this module reproduces its free-space path.

Limits: A_LIN = 1.0 m/s^2 (0 -> 1 m/s in 1 s) and A_ANG = 4.0 rad/s^2 (0 -> 1.5 rad/s in
0.375 s), roughly what a small indoor robot's wheel torque controller delivers.
"""

from __future__ import annotations

import math

import numpy as np

from psl_repro.outcomes import STEP_SECONDS

DT = STEP_SECONDS  # s, one control step (20 Hz; psl_repro/outcomes.py)
SUBSTEPS = 10
ROBOT_RADIUS = 0.3  # m
V_MAX = 1.0  # m/s, |u_lin| limit
W_MAX = 1.5  # rad/s, |u_ang| limit
A_LIN = 1.0  # m/s^2
A_ANG = 4.0  # rad/s^2


def clip_command(u_lin: float, u_ang: float) -> tuple[float, float]:
    """A command clipped to the robot's limits (NaN counts as 0)."""
    u_lin = 0.0 if u_lin != u_lin else min(V_MAX, max(-V_MAX, float(u_lin)))
    u_ang = 0.0 if u_ang != u_ang else min(W_MAX, max(-W_MAX, float(u_ang)))
    return u_lin, u_ang


def ramp(v_start: float, u: float, k: int, dv: float) -> float:
    """Speed after k substeps of bounded-acceleration control from v_start toward u."""
    return v_start + min(k * dv, max(-k * dv, u - v_start))


class Unicycle:
    """Stepwise model in plain floats (a few µs per step), for step-by-step dead reckoning.

    ``step(u_lin, u_ang)`` advances one control step and returns the new pose.
    """

    __slots__ = ("x", "y", "theta", "v", "w", "substeps", "h", "a_lin", "a_ang")

    def __init__(self, x: float, y: float, theta: float, v: float = 0.0, w: float = 0.0,
                 dt: float = DT, substeps: int = SUBSTEPS, a_lin: float = A_LIN, a_ang: float = A_ANG):
        self.x, self.y, self.theta = float(x), float(y), float(theta)
        self.v, self.w = float(v), float(w)
        self.substeps = int(substeps)
        self.h = dt / substeps
        self.a_lin, self.a_ang = a_lin, a_ang

    @property
    def pose(self) -> tuple[float, float, float]:
        return self.x, self.y, self.theta

    def step(self, u_lin: float, u_ang: float) -> tuple[float, float, float]:
        u_lin, u_ang = clip_command(u_lin, u_ang)
        h = self.h
        dv, dw = self.a_lin * h, self.a_ang * h
        x, y, th, v0, w0 = self.x, self.y, self.theta, self.v, self.w
        cos, sin = math.cos, math.sin
        ev, ew = u_lin - v0, u_ang - w0
        v, w = v0, w0
        for k in range(1, self.substeps + 1):
            # same value as v0 + min(k dv, max(-k dv, ev)), written out for speed
            kv, kw = k * dv, k * dw
            v = v0 + (kv if ev > kv else (-kv if ev < -kv else ev))
            w = w0 + (kw if ew > kw else (-kw if ew < -kw else ew))
            x += v * cos(th) * h
            y += v * sin(th) * h
            th += w * h
        self.x, self.y, self.theta, self.v, self.w = x, y, th, v, w
        return x, y, th


def speed_profile(v0: float, u: np.ndarray, a: float, h: float, substeps: int) -> np.ndarray:
    """Substep speeds (T, substeps) of the bounded-acceleration controller for commands u (T,).

    Within a step the speed is a clipped ramp from the step's start speed, so only the T
    start speeds need a sequential loop; the substeps are vectorised.
    """
    u = np.asarray(u, dtype=float)
    T = len(u)
    dvN = a * h * substeps
    starts = np.empty(T)
    v = float(v0)
    for t, ut in enumerate(u.tolist()):
        starts[t] = v
        v = v + min(dvN, max(-dvN, ut - v))
    k = np.arange(1, substeps + 1) * (a * h)
    return starts[:, None] + np.clip((u - starts)[:, None], -k, k)


def integrate_commands(pose0, u_lin, u_ang, dt: float = DT, substeps: int = SUBSTEPS,
                       v0: float = 0.0, w0: float = 0.0, a_lin: float = A_LIN, a_ang: float = A_ANG) -> np.ndarray:
    """Poses (T+1, 3) from ``pose0`` under commands u[0..T-1]: row t+1 = row t advanced by u[t].

    The speeds start at (v0, w0) (default: standing still). Commands are clipped to the limits.
    Same model and arithmetic as :class:`Unicycle`.
    """
    u_lin = np.clip(np.nan_to_num(np.asarray(u_lin, dtype=float)), -V_MAX, V_MAX)
    u_ang = np.clip(np.nan_to_num(np.asarray(u_ang, dtype=float)), -W_MAX, W_MAX)
    if u_lin.shape != u_ang.shape or u_lin.ndim != 1:
        raise ValueError("u_lin and u_ang must be 1-D arrays of the same length")
    T = len(u_lin)
    h = dt / substeps
    x0, y0, th0 = (float(c) for c in pose0)
    poses = np.empty((T + 1, 3))
    poses[0] = x0, y0, th0
    if T == 0:
        return poses
    v = speed_profile(v0, u_lin, a_lin, h, substeps).reshape(-1)
    w = speed_profile(w0, u_ang, a_ang, h, substeps).reshape(-1)
    # theta_k = theta_{k-1} + w_k h; positions use the heading before the substep
    th = np.cumsum(np.concatenate([[th0], w * h]))
    xs = np.cumsum(np.concatenate([[x0], v * np.cos(th[:-1]) * h]))
    ys = np.cumsum(np.concatenate([[y0], v * np.sin(th[:-1]) * h]))
    k = np.arange(0, T + 1) * substeps
    poses[:, 0] = xs[k]
    poses[:, 1] = ys[k]
    poses[:, 2] = th[k]
    return poses
