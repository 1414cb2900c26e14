"""The 270° laser: a vectorised numpy ray caster and the 20-sector reduction (paper, Section 5; docs/world.md).

Beam i points at -135° + i° relative to the heading (271 beams); a beam that hits nothing
reads ``max_range``. Sector s holds the beams with angle in [-135 + 13.5 s, -135 + 13.5 (s+1))
degrees, the last sector also takes the +135° beam, and its value is the mean of its beams.

``cast_rays`` only tests each segment against the beams inside the angle it subtends as seen
from the origin (its angular span) and skips the back edges of furniture, which is what
keeps a scan of the apartment near 0.1 ms; ``cast_rays_dense`` tests every beam against
every segment and is kept as the reference the tests and the benchmark compare with.
"""

from __future__ import annotations

import math

import numpy as np

from psl_repro.events import LASER_RANGE, N_SECTORS

N_BEAMS = 271
BEAM_ANGLES = np.deg2rad(np.arange(N_BEAMS, dtype=float) - 135.0)  # rad, relative to heading
SECTOR_WIDTH_DEG = 13.5

#: sector index of every beam: floor(i / 13.5), the +135° beam folded into the last sector
BEAM_SECTOR = np.minimum((np.arange(N_BEAMS) / SECTOR_WIDTH_DEG).astype(int), N_SECTORS - 1)
_SECTOR_START = np.searchsorted(BEAM_SECTOR, np.arange(N_SECTORS))
_SECTOR_COUNT = np.bincount(BEAM_SECTOR, minlength=N_SECTORS).astype(float)

_TWO_PI = 2.0 * math.pi
_SPAN_EPS = 1e-9  # beam units: a beam this close outside a span still tests the segment
_NO_SIDES = np.zeros(0, dtype=bool)
_FIRST, _SECOND, _LAST = float(BEAM_ANGLES[0]), float(BEAM_ANGLES[1]), float(BEAM_ANGLES[-1])
_TURNS: dict[int, np.ndarray] = {}  # np.arange(period) of the compiled cast, made once per period
_NO_NOISE = np.zeros(0)


def sector_means(ranges: np.ndarray) -> np.ndarray:
    """The 20 sector means of a (..., 271) scan."""
    r = np.asarray(ranges, dtype=float)
    return np.add.reduceat(r, _SECTOR_START, axis=-1) / _SECTOR_COUNT


def cast_rays_dense(segments: np.ndarray, origin, angles: np.ndarray, max_range: float = LASER_RANGE) -> np.ndarray:
    """Ranges along world-frame ``angles`` from ``origin``, testing every beam on every segment."""
    seg = np.asarray(segments, dtype=float).reshape(-1, 4)
    ang = np.asarray(angles, dtype=float)
    out = np.full(ang.shape, float(max_range))
    if len(seg) == 0:
        return out
    ox, oy = float(origin[0]), float(origin[1])
    px, py = seg[:, 0] - ox, seg[:, 1] - oy
    ex, ey = seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1]
    dx, dy = np.cos(ang)[:, None], np.sin(ang)[:, None]
    denom = dx * ey - dy * ex
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (px * ey - py * ex) / denom
        s = (px * dy - py * dx) / denom
    hit = (denom != 0) & (t > 0) & (s >= 0) & (s <= 1)
    t = np.where(hit, t, np.inf).min(axis=1)
    return np.minimum(out, t)


def cast_rays(segments: np.ndarray, origin, angles: np.ndarray, max_range: float = LASER_RANGE,
              one_sided: np.ndarray | None = None, kernels=None) -> np.ndarray:
    """Ranges along the world-frame beam ``angles`` from ``origin``.

    ``angles`` must be ascending and evenly spaced, with a whole number of steps in a turn
    (as the laser's 1° beams are); other angle sets fall back to :func:`cast_rays_dense`.

    Each segment is tested only against the beams inside the angle it subtends from the
    origin. Inside that span a beam meets the segment exactly where it meets the segment's
    line, at ``t = cross(p - o, e) / cross(d, e)``, so no in-segment test is needed; a beam
    that exactly grazes a segment's end counts as a hit.

    ``one_sided`` (bool per segment) marks edges of closed counter-clockwise polygons
    (furniture): from outside such a polygon a ray reaches a back edge only after a front
    edge, so back edges are skipped. The origin must then lie outside those polygons.
    """
    seg = np.asarray(segments, dtype=float).reshape(-1, 4)
    ang = np.asarray(angles, dtype=float)
    B = ang.shape[0]
    if len(seg) == 0 or B == 0:
        return np.full(B, float(max_range))
    step = float(ang[1] - ang[0]) if B > 1 else 0.0
    period = int(round(_TWO_PI / step)) if step > 0 else 0
    if (B < 2 or period < B or abs(period * step - _TWO_PI) > 1e-9
            or abs(float(ang[-1] - ang[0]) - step * (B - 1)) > 1e-9):
        return cast_rays_dense(seg, origin, ang, max_range)
    a0 = float(ang[0])
    ox, oy = float(origin[0]), float(origin[1])
    rel = seg - np.array((ox, oy, ox, oy))
    back = a0 - 0.5 * (_TWO_PI - step * (B - 1))
    if kernels is not None:  # the same cast, compiled after the arctangents (world/_compiled.py)
        th = a0 + step * np.arange(period)
        sides = _NO_SIDES if one_sided is None else np.asarray(one_sided, dtype=bool)
        return kernels.cast_spans(rel, np.arctan2(rel[:, 1::2], rel[:, 0::2]), sides, np.cos(th), np.sin(th),
                                  period, B, step, a0, back, float(max_range), _SPAN_EPS)
    edge = np.empty((len(rel), 3))  # ex, ey, cross(p - o, e)
    np.subtract(rel[:, 2], rel[:, 0], out=edge[:, 0])
    np.subtract(rel[:, 3], rel[:, 1], out=edge[:, 1])
    edge[:, 2] = rel[:, 0] * edge[:, 1] - rel[:, 1] * edge[:, 0]  # < 0: origin right of p -> q
    if one_sided is not None:
        keep = ~np.asarray(one_sided, dtype=bool) | (edge[:, 2] < 0)
        rel, edge = rel[keep], edge[keep]
    # Endpoint angles in beam units: beam i sits at i, one turn is ``period`` units, and the
    # wrap-around is put in the middle of the blind spot behind the scanner (``back``).
    pos = np.arctan2(rel[:, 1::2], rel[:, 0::2])
    pos -= back
    pos %= _TWO_PI
    pos *= 1.0 / step
    pos -= (a0 - back) / step
    lo = pos.min(axis=1)
    hi = pos.max(axis=1)
    wraps = (hi - lo) > 0.5 * period  # the short arc between the ends passes behind
    first = np.ceil(np.where(wraps, hi - period, lo) - _SPAN_EPS).astype(np.intp)
    counts = np.floor(np.where(wraps, lo, hi) + _SPAN_EPS).astype(np.intp) + 1 - first
    np.maximum(counts, 0, out=counts)
    total = int(counts.sum())
    out = np.full(period, float(max_range))  # beams, then the blind spot (discarded)
    if total == 0:
        return out[:B]
    k = np.arange(total) - np.repeat(np.cumsum(counts) - counts - first, counts)
    k %= period
    prm = edge[np.repeat(np.arange(len(edge)), counts)]
    th = a0 + step * np.arange(period)
    c = np.cos(th)[k]
    s = np.sin(th)[k]
    denom = c * prm[:, 1] - s * prm[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = prm[:, 2] / denom
    t[~(t > 0)] = np.inf  # origin on a segment's line: no hit
    np.minimum.at(out, k, t)
    return out[:B]


class Laser:
    """A 271-beam, 270° laser with Gaussian range noise, over a static segment array."""

    def __init__(self, segments: np.ndarray, noise_sigma: float = 0.01, max_range: float = LASER_RANGE,
                 one_sided: np.ndarray | None = None, kernels=None):
        if noise_sigma < 0:
            raise ValueError(f"noise_sigma must be >= 0, got {noise_sigma}")
        self.segments = np.ascontiguousarray(np.asarray(segments, dtype=float).reshape(-1, 4))
        self.one_sided = None if one_sided is None else np.asarray(one_sided, dtype=bool).copy()
        self.noise_sigma = float(noise_sigma)
        self.max_range = float(max_range)
        self.kernels = kernels  # world/_compiled.py; None: numpy

    def ranges(self, pose) -> np.ndarray:
        """Noise-free ranges of the 271 beams at ``pose`` = (x, y, theta)."""
        if self.kernels is not None:
            return self._ranges_compiled(pose)
        return cast_rays(self.segments, pose[:2], BEAM_ANGLES + float(pose[2]), self.max_range, self.one_sided,
                         self.kernels)

    def _ranges_compiled(self, pose) -> np.ndarray:
        """``cast_rays`` for the laser's own beams, its angle arithmetic done on the three angles
        it uses (each as ``BEAM_ANGLES + theta`` would hold it), then the kernel."""
        th = float(pose[2])
        a0, a1 = _FIRST + th, _SECOND + th
        step = a1 - a0
        period = int(round(_TWO_PI / step))
        if (period < N_BEAMS or abs(period * step - _TWO_PI) > 1e-9
                or abs((_LAST + th - a0) - step * (N_BEAMS - 1)) > 1e-9):
            return cast_rays(self.segments, pose[:2], BEAM_ANGLES + th, self.max_range, self.one_sided, self.kernels)
        ox, oy = float(pose[0]), float(pose[1])
        rel = self.segments - np.array((ox, oy, ox, oy))
        back = a0 - 0.5 * (_TWO_PI - step * (N_BEAMS - 1))
        turn = _TURNS.get(period)
        if turn is None:
            turn = _TURNS[period] = np.arange(period)
        ang = a0 + step * turn
        sides = _NO_SIDES if self.one_sided is None else self.one_sided
        return self.kernels.cast_spans(rel, np.arctan2(rel[:, 1::2], rel[:, 0::2]), sides, np.cos(ang), np.sin(ang),
                                       period, N_BEAMS, step, a0, back, self.max_range, _SPAN_EPS)

    @classmethod
    def for_plan(cls, plan, noise_sigma: float = 0.01, max_range: float = LASER_RANGE, kernels=None) -> "Laser":
        """A laser over a floor plan's walls and furniture (furniture edges one-sided)."""
        return cls(plan.segments, noise_sigma, max_range, one_sided=plan.one_sided, kernels=kernels)

    def scan(self, pose, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(ranges (271,), sectors (20,)) at ``pose``.

        Noise N(0, sigma) is drawn for all 271 beams every scan (so the stream of draws does
        not depend on the geometry) and added to the beams that hit something; a beam without
        a return reads exactly max_range. Ranges are clipped to [0, max_range].
        """
        r = self.ranges(pose)
        if self.kernels is not None:  # the same noise draw and sums, compiled (world/_compiled.py)
            noise = rng.normal(0.0, self.noise_sigma, N_BEAMS) if self.noise_sigma > 0 else _NO_NOISE
            sectors = np.empty(N_SECTORS)
            self.kernels.noisy_sectors(r, noise, self.max_range, _SECTOR_START, _SECTOR_COUNT, sectors)
            return r, sectors
        if self.noise_sigma > 0:
            noise = rng.normal(0.0, self.noise_sigma, N_BEAMS)
            r = np.where(r < self.max_range, np.clip(r + noise, 0.0, self.max_range), r)
        return r, sector_means(r)
