"""Per-cycle figures of a solved loop: flapping extremes, stroke split, speeds, trail shape."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from functools import partial

import numpy as np

TRAIL_SHAPES = ("arc", "leaf", "figure-eight")

#: Two strokes closer than this (mm along c3) count as the same path.
TRAIL_TOLERANCE_MM = 1e-6


@dataclass(frozen=True)
class Summary:
    """What one crank turn does (angles in deg, speeds in m/s, slides in mm)."""

    flap_min_deg: float
    flap_max_deg: float
    flap_pp_deg: float
    upstroke_fraction: float      # share of the cycle with the flapping angle rising
    downstroke_fraction: float
    lever_tip_speed_max_m_s: float
    wing_tip_speed_max_m_s: float
    slide_stroke_mm: tuple[float, float, float]   # c1, c2, c3 (max - min over the cycle)
    stroke_limit_mm: float
    trail_shape: str              # one of TRAIL_SHAPES

    def as_dict(self) -> dict:
        out = asdict(self)
        out["slide_stroke_mm"] = dict(zip(("c1", "c2", "c3"), self.slide_stroke_mm))
        return out


def flap_extremes(theta: np.ndarray, psi: np.ndarray,
                  refine: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Crank angles and values (rad) of the flapping minimum and maximum, each (M, 2), of psi
    (M, N) sampled at theta (N,).

    `refine(idx)` takes the extreme samples (M, 2) and returns the refined crank angles and
    values (M, 2) (the spatial reading: Newton on the closed form, exact to rounding; the planar
    one: `parabolic_extremes` on its law); without it, parabolas through the samples alone.
    """
    idx = extreme_samples(psi)
    centre, peak = (refine or partial(parabolic_extremes, theta, psi, flap=None))(idx)
    return np.mod(centre, 2.0 * math.pi), settle_extremes(peak, np.take_along_axis(psi, idx, 1))


def extreme_samples(psi: np.ndarray) -> np.ndarray:
    """Indices (M, 2) of the smallest and the largest sample of each row of psi (M, N)."""
    return np.stack([np.argmin(psi, axis=1), np.argmax(psi, axis=1)], axis=1)


def settle_extremes(peak: np.ndarray, sampled: np.ndarray) -> np.ndarray:
    """Refined (min, max) (M, 2), never less extreme than the samples (M, 2) they came from."""
    return np.stack([np.minimum(peak[:, 0], sampled[:, 0]),
                     np.maximum(peak[:, 1], sampled[:, 1])], axis=1)


def parabolic_extremes(theta: np.ndarray, psi: np.ndarray, idx: np.ndarray,
                       flap: Callable[[np.ndarray], np.ndarray] | None
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Extremes (crank angles, values (M, 2)) by a parabola through the extreme sample idx
    (M, 2) of psi (M, N) and its neighbours, then (with the closed-form `flap`, psi (M, K) of
    theta (M, K)) two parabolas through closed-form points ever closer: the vertex is then
    within ~1e-9 rad and the value exact to rounding, however coarse the sampling."""
    m, n = psi.shape
    rows = np.arange(m)[:, None]
    h = 2.0 * math.pi / n
    values = psi[rows[..., None], (idx[..., None] + np.array([-1, 0, 1])) % n]
    h0 = h
    step = _vertex(values, h, h0)
    centre = theta[idx] + step
    for shrink in ((1e-2, 1e-2) if flap is not None else ()):
        h = h * shrink
        grid = (centre[..., None] + h * np.array([-1.0, 0.0, 1.0])).reshape(m, 6)
        values = flap(grid).reshape(m, 2, 3)
        step = _vertex(values, h, h0)
        centre = centre + step
    lo, mid, hi = values[..., 0], values[..., 1], values[..., 2]
    return centre, mid + 0.25 * (hi - lo) * step / h


def periodic_peak(values: np.ndarray) -> np.ndarray:
    """Maximum (M,) of periodic samples (M, N), refined by the parabola through the largest
    sample and its neighbours (never below the largest sample)."""
    return triple_peak(peak_triples(values))


def peak_triples(values: np.ndarray) -> np.ndarray:
    """The largest sample of each row of periodic samples (M, N) between its neighbours: (M, 3).

    The first largest sample counts (NaN counts as largest, as in `np.argmax`)."""
    n = values.shape[1]
    i = np.argmax(values, axis=1)[:, None]
    return np.take_along_axis(values, (i + np.array([-1, 0, 1])) % n, axis=1)


def triple_peak(triples: np.ndarray) -> np.ndarray:
    """Vertex (...) of the parabola through (lo, mid, hi) (..., 3) around the largest sample
    mid, never below it."""
    lo, mid, hi = triples[..., 0], triples[..., 1], triples[..., 2]
    curv = lo - 2.0 * mid + hi
    with np.errstate(divide="ignore", invalid="ignore"):
        lift = np.where(curv < 0.0, -0.125 * (hi - lo) ** 2 / curv, 0.0)
    return mid + np.clip(np.nan_to_num(lift), 0.0, None)


def _vertex(values: np.ndarray, h: float, limit: float) -> np.ndarray:
    """Offset of the vertex of the parabola through (-h, 0, h) -> values (..., 3), at most
    `limit` either way."""
    lo, mid, hi = values[..., 0], values[..., 1], values[..., 2]
    curv = lo - 2.0 * mid + hi
    safe = np.where(curv == 0.0, 1.0, curv)
    return np.clip(np.where(curv == 0.0, 0.0, 0.5 * h * (lo - hi) / safe), -limit, limit)


def upstroke_fraction(theta_min: np.ndarray, theta_max: np.ndarray) -> np.ndarray:
    """Share of the turn from the flapping minimum to the maximum (crank turns uniformly)."""
    return np.mod(theta_max - theta_min, 2.0 * math.pi) / (2.0 * math.pi)


def trail_shape(psi: np.ndarray, slide: np.ndarray) -> str:
    """Classify the tip trail unrolled on its cylinder about c3: (psi, c3 slide).

    The two strokes (minimum -> maximum and back) are compared at the same flapping angle; the
    number of times they swap sides is the number of self-crossings: none is a leaf, one or more
    a figure-of-eight; strokes on top of each other are a plain arc.
    """
    n = len(psi)
    i_min, i_max = int(np.argmin(psi)), int(np.argmax(psi))
    up = np.arange(i_min, i_min + (i_max - i_min) % n + 1) % n
    down = np.arange(i_max, i_max + (i_min - i_max) % n + 1) % n
    u_up, w_up = psi[up], slide[up]
    u_dn, w_dn = psi[down][::-1], slide[down][::-1]
    if len(up) < 3 or len(down) < 3:
        return "arc"
    if np.any(np.diff(u_up) < 0) or np.any(np.diff(u_dn) < 0):
        return _shape_from_crossings(_self_crossings(np.column_stack([psi, slide])),
                                     float(np.ptp(slide)))
    grid = u_up[1:-1]
    gap = w_up[1:-1] - np.interp(grid, u_dn, w_dn)
    if np.max(np.abs(gap), initial=0.0) < TRAIL_TOLERANCE_MM:
        return "arc"
    signs = np.sign(gap[np.abs(gap) >= TRAIL_TOLERANCE_MM])
    return _shape_from_crossings(int(np.count_nonzero(np.diff(signs))), 1.0)


def _shape_from_crossings(crossings: int, spread: float) -> str:
    if spread < TRAIL_TOLERANCE_MM:
        return "arc"
    return "leaf" if crossings == 0 else "figure-eight"


def _self_crossings(points: np.ndarray) -> int:
    """Proper crossings between non-adjacent segments of a closed polyline (M, 2)."""
    a, b = points, np.roll(points, -1, axis=0)
    d = b - a
    rel = a[None, :, :] - a[:, None, :]
    cross = d[:, None, 0] * d[None, :, 1] - d[:, None, 1] * d[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (rel[..., 0] * d[None, :, 1] - rel[..., 1] * d[None, :, 0]) / cross
        s = (rel[..., 0] * d[:, None, 1] - rel[..., 1] * d[:, None, 0]) / cross
    m = len(points)
    idx = np.arange(m)
    gap = np.abs(idx[:, None] - idx[None, :])
    far = (gap > 1) & (gap < m - 1)
    hit = far & (t > 0) & (t < 1) & (s > 0) & (s < 1)
    return int(np.count_nonzero(np.triu(hit)))
