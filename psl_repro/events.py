"""The one place that fixes the robot's event layout (Section 5 of the paper: 2 motor and 20 laser dimensions).

An event is ``e_t = (u_ang[t-1], u_lin[t-1], y_t[0..19])``: the command in force during
the step that led to the scan, then the 20 laser sectors in metres. Every module that
builds or reads events uses these names and slices; PSL itself only sees arrays.

Logging convention (demo_events and trial_events): the row of step ``t`` holds the pose
and scan ``y_t`` observed at time ``t`` and the command ``u_t`` issued after seeing it,
which is in force from ``t`` to ``t+1``. So ``event(t) = (u_ang[t-1], u_lin[t-1], laser[t])``
with a zero command before step 0.
"""

from __future__ import annotations

import numpy as np

try:  # the ufunc np.clip calls (numpy/_core/_methods.py), for one event's 20 values
    from numpy._core.umath import clip as _clip
except ImportError:  # numpy < 2
    from numpy.core.umath import clip as _clip

N_SECTORS = 20
LASER_RANGE = 16.0

#: Dimension names in event order.
DIMS: tuple[str, ...] = ("u_ang", "u_lin") + tuple(f"laser_{i}" for i in range(N_SECTORS))
D = len(DIMS)
U_ANG = 0
U_LIN = 1
MOTOR = slice(0, 2)
LASER = slice(2, 2 + N_SECTORS)

#: Membership widths (cone zero) per dimension: the paper's ε for the laser; docs/psl.md for the commands.
WIDTH_U_ANG = 0.15  # rad/s
WIDTH_U_LIN = 0.2  # m/s
WIDTH_LASER = 1.6  # m, the paper's epsilon


def default_widths(laser: float = WIDTH_LASER, u_ang: float = WIDTH_U_ANG, u_lin: float = WIDTH_U_LIN) -> np.ndarray:
    """Widths in event order."""
    w = np.empty(D)
    w[U_ANG] = u_ang
    w[U_LIN] = u_lin
    w[LASER] = laser
    return w


def make_event(u_lin: float, u_ang: float, sectors: np.ndarray) -> np.ndarray:
    """One event from the previous command and the current 20 sectors."""
    e = np.empty(D)
    e[U_ANG] = u_ang
    e[U_LIN] = u_lin
    _clip(sectors, 0.0, LASER_RANGE, out=e[LASER])  # np.clip's own ufunc, without its wrapper's cost
    return e


def events_from_log(u_lin: np.ndarray, u_ang: np.ndarray, laser: np.ndarray) -> np.ndarray:
    """Events (T, D) from logged columns, where row t's command is the one issued at t."""
    laser = np.asarray(laser, dtype=float)
    T = laser.shape[0]
    ev = np.empty((T, D))
    ev[0, MOTOR] = 0.0
    ev[1:, U_ANG] = np.asarray(u_ang, dtype=float)[:-1]
    ev[1:, U_LIN] = np.asarray(u_lin, dtype=float)[:-1]
    ev[:, LASER] = np.clip(laser, 0.0, LASER_RANGE)
    return ev
