"""A simulated human driving the robot with a joystick along a behaviour's route (docs/world.md).

The driver watches the robot (its true pose) and steers toward a point a little ahead on the
route (look-ahead steering, so corners are cut like a person cuts them, not tracked
perfectly). It slows down for sharp heading errors, for turns coming up and where the route
is narrow (doorways), and brakes into the goal. Its stick moves through a first-order lag
(the reaction time, 0.2-0.4 s) plus slow, small hand noise, and a small dead zone around the
centre. When the robot is inside the goal circle it lets go of the stick and waits about 1 s.

Each demonstration draws its own driver style (cruise speed, look-ahead, lag, gains, noise)
from its generator, so the four demonstrations of a behaviour differ like four runs by a person.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from psl_repro.world import geometry as geo
from psl_repro.world.floorplan import Behavior, FloorPlan
from psl_repro.world.kinematics import DT, ROBOT_RADIUS, V_MAX, W_MAX

START_JITTER_XY = 0.15  # m, uniform per axis
START_JITTER_HEADING = math.radians(10.0)
DEAD_ZONE = 0.02  # stick values below this read as zero
_DS = 0.05  # m, route resampling step
#: Mean of the drawn standing start (``start_delay``, uniform 0.2-0.6 s); the ``demo_standing``
#: setting shifts the draw so its mean is another time (docs/coherence.md).
START_DELAY_MEAN = 0.4


@dataclass(frozen=True)
class DriverStyle:
    cruise: float  # m/s on open straight stretches
    lookahead: float  # m ahead on the route
    tau: float  # s, reaction lag (first-order)
    k_turn: float  # rad/s of stick per rad of heading error
    w_limit: float  # rad/s, how hard the driver turns at most
    noise_lin: float  # m/s, stick noise standard deviation
    noise_ang: float  # rad/s
    noise_tau: float  # s, correlation time of the hand noise
    stop_radius: float  # m, lets go of the stick this close to the goal centre
    start_delay: float  # s before the first touch of the stick
    wait: float  # s standing still at the goal before the recording ends
    line_sigma: float = 0.0  # m, lateral spread of the driver's own line on open stretches
    line_length: float = 2.0  # m, how far along the route the line's offset stays alike
    lapse_rate: float = 0.0  # 1/s, how often attention drifts on open stretches
    lapse_bias: float = 0.0  # rad/s, the stick's drift during a lapse
    lapse_duration: float = 1.0  # s, mean length of a lapse


def draw_style(rng: np.random.Generator, standing: float = START_DELAY_MEAN) -> DriverStyle:
    """One demonstration's driver: its speed, look-ahead, lag, noise and lapses (docs/world.md).

    Two more human traits exist as style fields but stay off here, because both made the
    paper's demonstration check worse on the default apartment (docs/world.md gives the
    measurements): the driver's own sideways line (``line_sigma``) and lapses of attention
    with their corrections (``lapse_rate``).

    ``standing``: the mean time (s) the driver stands before touching the stick; the draw keeps
    its ±0.2 s spread and every other draw is unchanged.
    """
    shift = 0.0 if standing == START_DELAY_MEAN else float(standing) - START_DELAY_MEAN
    return DriverStyle(
        cruise=float(rng.uniform(0.8, 0.95)),
        lookahead=float(rng.uniform(0.55, 0.8)),
        tau=float(rng.uniform(0.2, 0.4)),
        k_turn=float(rng.uniform(1.8, 2.4)),
        w_limit=float(rng.uniform(1.1, 1.4)),
        noise_lin=float(rng.uniform(0.02, 0.04)),
        noise_ang=float(rng.uniform(0.04, 0.08)),
        noise_tau=float(rng.uniform(0.4, 0.8)),
        stop_radius=float(rng.uniform(0.15, 0.3)),
        start_delay=max(0.0, float(rng.uniform(0.2, 0.6)) + shift),
        wait=float(rng.uniform(0.9, 1.2)),
    )


def jittered_start(plan: FloorPlan, area: str, rng: np.random.Generator) -> tuple[float, float, float]:
    """The area's pose with ±0.15 m per axis and ±10° of uniform jitter."""
    x, y, th = plan.area_pose(area)
    dx, dy = rng.uniform(-START_JITTER_XY, START_JITTER_XY, 2)
    dth = rng.uniform(-START_JITTER_HEADING, START_JITTER_HEADING)
    return x + float(dx), y + float(dy), th + float(dth)


@dataclass(frozen=True, eq=False)
class RoutePreview:
    """What the driver knows of the route ahead, precomputed per resampled point."""

    points: np.ndarray  # (M, 2) every 5 cm
    s: np.ndarray  # (M,) arc length
    turn_ahead: np.ndarray  # (M,) largest heading change within the next TURN_WINDOW metres
    clear_ahead: np.ndarray  # (M,) smallest clearance within the next NARROW_WINDOW metres
    clear_near: np.ndarray  # (M,) smallest clearance within NEAR_WINDOW metres either side

    TURN_WINDOW = 1.5
    NARROW_WINDOW = 1.2
    NEAR_WINDOW = 0.5

    @classmethod
    def build(cls, plan: FloorPlan, route: np.ndarray) -> "RoutePreview":
        pts, heading = geo.resample_path(route, _DS)
        pts = np.vstack([pts, route[-1:]])
        heading = np.concatenate([heading, heading[-1:]])
        psi = np.unwrap(heading)
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        clear = plan.clearance(pts)
        M = len(pts)
        nt = int(round(cls.TURN_WINDOW / _DS))
        nn = int(round(cls.NARROW_WINDOW / _DS))
        nb = int(round(cls.NEAR_WINDOW / _DS))
        turn = np.empty(M)
        ahead = np.empty(M)
        near = np.empty(M)
        for i in range(M):
            turn[i] = np.abs(psi[i:i + nt + 1] - psi[i]).max()
            ahead[i] = clear[i:i + nn + 1].min()
            near[i] = clear[max(0, i - nb):i + nb + 1].min()
        return cls(points=pts, s=s, turn_ahead=turn, clear_ahead=ahead, clear_near=near)


LINE_MARGIN = 0.1  # m, free space the driver keeps between the robot and a wall on its own line
LAPSE_OPEN = 0.25  # m of room beside the line needed before attention may drift
LAPSE_WALL = 0.25  # m: a drifting robot this close to a wall is corrected at once


def driver_line(plan: FloorPlan, route: RoutePreview, style: DriverStyle, rng: np.random.Generator) -> np.ndarray:
    """The line this driver follows: the route shifted sideways by a smooth random offset.

    A person's runs through a hall or a door never coincide: each keeps its own distance
    from the walls, so the offset is an Ornstein-Uhlenbeck process in arc length (spread
    ``line_sigma``, correlation ``line_length``), limited by the room beside the route
    (doors leave about +-0.1 m) and faded out at the start and the goal.
    """
    pts, s = route.points, route.s
    M = len(pts)
    if M < 3 or style.line_sigma <= 0:
        return pts.copy()
    tang = np.gradient(pts, axis=0)
    tang /= np.maximum(np.hypot(tang[:, 0], tang[:, 1]), 1e-12)[:, None]
    normal = np.column_stack([-tang[:, 1], tang[:, 0]])
    rho = math.exp(-_DS / style.line_length)
    xi = rng.standard_normal(M)
    off = np.empty(M)
    off[0] = style.line_sigma * xi[0]
    for i in range(1, M):
        off[i] = rho * off[i - 1] + style.line_sigma * math.sqrt(1 - rho * rho) * xi[i]
    fade = np.clip(s / 1.0, 0.0, 1.0) * np.clip((s[-1] - s) / 1.2, 0.0, 1.0)
    room = np.maximum(0.0, route.clear_near - ROBOT_RADIUS - LINE_MARGIN)
    off = np.clip(off * fade, -room, room)
    k = int(round(0.5 / _DS))  # smooth the kinks that clipping leaves (0.5 m window)
    off = np.convolve(np.pad(off, k, mode="edge"), np.ones(2 * k + 1) / (2 * k + 1), mode="valid")
    for _ in range(8):  # keep the robot clear of walls on the line itself, side by side
        line = pts + normal * off[:, None]
        bad = plan.clearance(line) < ROBOT_RADIUS + LINE_MARGIN
        if not bad.any():
            break
        off[bad] *= 0.5
    return pts + normal * off[:, None]


class Teleoperator:
    """Drives one demonstration. Call ``act(pose, speed)`` once per control step."""

    def __init__(self, plan: FloorPlan, behavior: Behavior, style: DriverStyle, rng: np.random.Generator,
                 dt: float = DT):
        self.plan, self.behavior, self.style, self.rng, self.dt = plan, behavior, style, rng, dt
        self.route = RoutePreview.build(plan, behavior.route)
        self.line = driver_line(plan, self.route, style, rng)
        self.goal = np.array(plan.area_pose(behavior.goal)[:2])
        self.goal_radius = plan.area(behavior.goal).radius
        self.i = 0  # index of the route point the robot is at
        self.u = np.zeros(2)  # lagged stick (u_lin, u_ang)
        self.noise = np.zeros(2)
        self.t = 0.0
        self.phase = "waiting to start"
        self.still_since: float | None = None
        self.done = False
        self.lapse_left = 0.0  # s of drifting attention still to come
        self.lapse_bias = 0.0

    def _progress(self, xy: np.ndarray) -> int:
        lo = self.i
        hi = min(len(self.route.points), lo + int(2.0 / _DS))
        d = np.hypot(*(self.route.points[lo:hi] - xy).T)
        return lo + int(np.argmin(d))

    def _desired(self, x: float, y: float, theta: float, speed: float) -> tuple[float, float]:
        st, rt = self.style, self.route
        xy = np.array([x, y])
        self.i = self._progress(xy)
        # a driver looks less far ahead (follows the route more closely) through narrow places
        careful = min(1.0, max(0.5, (rt.clear_near[self.i] - ROBOT_RADIUS) / 0.5))
        j = min(len(rt.points) - 1, self.i + int(round(st.lookahead * careful / _DS)))
        tx, ty = self.line[j]
        alpha = float(geo.wrap_angle(math.atan2(ty - y, tx - x) - theta))
        d_goal = float(np.hypot(*(self.goal - xy)))
        k_turn = st.k_turn
        if self._lapse(xy, rt.clear_near[self.i]):
            k_turn *= 0.3  # attention elsewhere: steers weakly while the stick drifts
        w = max(-st.w_limit, min(st.w_limit, k_turn * alpha + self.lapse_bias))
        f_heading = max(0.0, math.cos(alpha)) ** 2
        f_turn = 1.0 - 0.4 * min(rt.turn_ahead[self.i] / (math.pi / 2), 1.0)
        clear = rt.clear_ahead[self.i] - ROBOT_RADIUS  # free space beside the robot
        f_narrow = min(1.0, max(0.55, 0.55 + clear / 0.9))
        v_brake = math.sqrt(2 * 0.45 * max(d_goal - 0.5 * st.stop_radius, 0.0)) + 0.05
        v = min(st.cruise * f_heading * f_turn * f_narrow, v_brake)
        return v, w

    def _lapse(self, xy: np.ndarray, clear_route: float) -> bool:
        """Whether attention drifts this step; a lapse ends at once near a wall (the correction)."""
        st = self.style
        if self.lapse_left > 0:
            self.lapse_left -= self.dt
            if self.lapse_left <= 0 or float(self.plan.clearance(xy[None])[0]) < ROBOT_RADIUS + LAPSE_WALL:
                self.lapse_left, self.lapse_bias = 0.0, 0.0
        elif (st.lapse_rate > 0 and clear_route - ROBOT_RADIUS >= LAPSE_OPEN and float(np.hypot(*(self.goal - xy))) > 1.5
              and self.rng.random() < st.lapse_rate * self.dt):
            self.lapse_left = float(np.clip(self.rng.exponential(st.lapse_duration), 0.3, 2.5))
            self.lapse_bias = st.lapse_bias * (1.0 if self.rng.random() < 0.5 else -1.0)
        return self.lapse_left > 0

    def act(self, pose, speed: float = 0.0) -> tuple[float, float]:
        """The stick command (u_lin, u_ang) issued now, having seen ``pose``."""
        st, dt = self.style, self.dt
        x, y, theta = (float(c) for c in pose)
        d_goal = float(np.hypot(self.goal[0] - x, self.goal[1] - y))
        if self.phase == "waiting to start":
            if self.t + 1e-9 >= st.start_delay:
                self.phase = "driving"
        if self.phase == "driving" and d_goal <= st.stop_radius:
            self.phase = "stopping"
        if self.phase == "driving":
            v_des, w_des = self._desired(x, y, theta, speed)
        else:
            v_des = w_des = 0.0
        # first-order reaction lag toward the intended stick position
        a = 1.0 - math.exp(-dt / st.tau)
        self.u += a * (np.array([v_des, w_des]) - self.u)
        # slow hand noise (Ornstein-Uhlenbeck), only while the hand is on the stick
        rho = math.exp(-dt / st.noise_tau)
        kick = self.rng.standard_normal(2) * math.sqrt(1.0 - rho * rho)
        self.noise = rho * self.noise + kick * np.array([st.noise_lin, st.noise_ang])
        u = self.u + (self.noise if self.phase == "driving" else 0.0)
        u_lin = min(V_MAX, max(-V_MAX, float(u[0])))
        u_ang = min(W_MAX, max(-W_MAX, float(u[1])))
        if abs(u_lin) < DEAD_ZONE:
            u_lin = 0.0
        if abs(u_ang) < DEAD_ZONE:
            u_ang = 0.0
        if self.phase == "stopping":
            if u_lin == 0.0 and u_ang == 0.0:
                self.u[:] = 0.0
                if abs(speed) < 1e-3:
                    if self.still_since is None:
                        self.still_since = self.t
                    elif self.t - self.still_since + 1e-9 >= st.wait:
                        self.done = True
        self.t += dt
        return u_lin, u_ang
