"""Sweep maps: two parameters over a grid, every cell solved by the same vectorised pipeline.

Each cell is exactly what `solve(design, samples)` gives for that design (same code, run on
a batch): peak-to-peak flapping, max wing-tip speed, or the reason the design is rejected.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from .cycle import Figures
from .design import Batch, Design, batch_of, numeric_names, parameter_range
from .errors import DesignError
from .reasons import reason_of
from .solver import check_cycle, crank_angles, evaluate, prepare

MAX_CELLS = 250_000         # 500 x 500
MAX_AXIS = 1_000
SWEEP_SAMPLES = 36          # crank angles per design in a map (solve with the same samples)
CHUNK = 4096                # most designs per block (bounds memory, paces progress)
MIN_CHUNK = 256             # fewest designs per block (a block has a fixed cost besides them;
#                             the sweep's throughput: docs/benchmarks.md, bench_sweep.py)
PROGRESS_STEPS = 8          # blocks a map is cut into at least, where it has enough cells


@dataclass(frozen=True)
class SweepMap:
    """A map over x (columns) and y (rows) of one base design.

    Attributes:
        flap_pp_deg, wing_tip_speed_max_m_s: (ny, nx), NaN where rejected.
        reason: (ny, nx) rejection reason code, "" where accepted.
    """

    base: Design
    x_param: str
    x_values: np.ndarray
    y_param: str
    y_values: np.ndarray
    samples: int
    flap_pp_deg: np.ndarray
    wing_tip_speed_max_m_s: np.ndarray
    reason: np.ndarray

    def as_dict(self) -> dict:
        def listed(a):
            return [[None if isinstance(v, float) and math.isnan(v) else v for v in row]
                    for row in a.tolist()]
        return {
            "base": self.base.as_dict(), "x_param": self.x_param, "y_param": self.y_param,
            "x_values": self.x_values.tolist(), "y_values": self.y_values.tolist(),
            "samples": self.samples, "flap_pp_deg": listed(self.flap_pp_deg),
            "wing_tip_speed_max_m_s": listed(self.wing_tip_speed_max_m_s),
            "reason": self.reason.tolist(),
        }


def sweep(design: Design, x_param: str, x_values, y_param: str, y_values,
          samples: int = SWEEP_SAMPLES,
          progress: Callable[[int, int], None] | None = None) -> SweepMap:
    """Solve every design of the grid `design` with x_param = x, y_param = y.

    Args:
        x_values, y_values: 1-D sequences (nx,), (ny,) in the parameters' units.
        samples: crank angles per design (8..360).
        progress: called with (cells done, cells in all) after each block.

    Raises:
        DesignError: a parameter that cannot be swept, or a grid over the size bound.
    """
    xs, ys = check_grid(x_param, x_values, y_param, y_values, samples)
    total = xs.size * ys.size
    pp, speed = np.full(total, np.nan), np.full(total, np.nan)
    codes = np.zeros(total, dtype=np.int16)
    theta = crank_angles(samples)
    figures = _figures_function(design.reading)
    chunk = min(CHUNK, max(MIN_CHUNK, total // PROGRESS_STEPS))
    for part, batch in grid_blocks(design, x_param, xs, y_param, ys, chunk):
        codes[part], fig = figures(batch, theta)
        ok = codes[part] == 0
        pp[part] = np.where(ok, np.degrees(fig.psi_max - fig.psi_min), np.nan)
        speed[part] = np.where(ok, fig.wing_speed_max / 1e3, np.nan)
        if progress is not None:
            progress(part.stop, total)
    shape = (ys.size, xs.size)
    return SweepMap(design, x_param, xs, y_param, ys, samples, pp.reshape(shape),
                    speed.reshape(shape), reason_of(codes).reshape(shape))


def grid_blocks(design: Design, x_param: str, xs: np.ndarray, y_param: str, ys: np.ndarray,
                chunk: int = CHUNK) -> Iterator[tuple[slice, Batch]]:
    """The grid's designs, row by row (y) and x within a row, in blocks of `chunk`: each
    (the block's slice of the flattened (ny, nx) grid, its `Batch`)."""
    gx, gy = np.meshgrid(xs, ys)
    flat_x, flat_y = gx.ravel(), gy.ravel()
    for start in range(0, flat_x.size, chunk):
        part = slice(start, min(start + chunk, flat_x.size))
        yield part, batch_of(design, **{x_param: flat_x[part], y_param: flat_y[part]})


def check_grid(x_param: str, x_values, y_param: str, y_values,
               samples: int) -> tuple[np.ndarray, np.ndarray]:
    """The two axes of a map as arrays, checked (the checks of every map, kinematic or not).

    Raises:
        DesignError: a parameter that cannot be swept, or a grid over the size bound.
    """
    xs, ys = _axis(x_param, x_values), _axis(y_param, y_values)
    if x_param == y_param:
        raise DesignError("invalid-parameter", "Pick two different parameters to sweep.",
                          y_param)
    if xs.size * ys.size > MAX_CELLS:
        raise DesignError("invalid-parameter", f"A map of {xs.size} x {ys.size} cells is too "
                          f"large: at most {MAX_CELLS} cells.", "x_values")
    if not 8 <= samples <= 360:
        raise DesignError("invalid-parameter", "samples must be from 8 to 360 for a map.",
                          "samples")
    return xs, ys


def _figures_function(reading: str) -> Callable[[Batch, np.ndarray], tuple[np.ndarray, Figures]]:
    """How a block of designs becomes (codes, figures): the compiled loop for the spherical
    readings when numba is there, else (and for the planar reading) `evaluate`."""
    if reading != "planar" and compiled_available():
        return compiled_figures
    return _evaluated


def _evaluated(batch: Batch, theta: np.ndarray) -> tuple[np.ndarray, Figures]:
    ev = evaluate(batch, theta, accelerations=False, poses=False)
    return ev.codes, ev.figures


def warm_up() -> bool:
    """Import, compile (or load from the disk cache) the compiled loop by solving a 2 x 2 map:
    call it in a background thread at start so that the first real map is fast. Returns
    whether the compiled loop is there."""
    if not compiled_available():
        return False
    base = Design()
    sweep(base, "crank_radius_mm", [1.0, 1.5], "rod_length_mm", [8.0, 9.6])
    return True


def warm_up_in_background() -> threading.Thread:
    """Start `warm_up` in a daemon thread (the server calls this at start) and return it."""
    thread = threading.Thread(target=warm_up, name="sweep-warm-up", daemon=True)
    thread.start()
    return thread


def compiled_available() -> bool:
    """Whether the compiled sweep loop can be used (numba imports)."""
    try:
        from . import sweep_kernel  # noqa: F401
    except ImportError:
        return False
    return True


def compiled_figures(batch: Batch, theta: np.ndarray) -> tuple[np.ndarray, Figures]:
    """(codes, figures) of a block of spatial or table-1 designs by the compiled loop: the same
    checks and figures as `evaluate`, to the last bit, for every accepted design (designs
    rejected before solving are not solved: their figures are zeros)."""
    from . import sweep_kernel

    geom, codes = prepare(batch)
    with np.errstate(all="ignore"):
        figures, finite = sweep_kernel.figures(geom, batch.lever_length_mm, batch.wing_span_mm,
                                               batch.crank_rad_s, theta, codes.codes != 0)
    check_cycle(batch, finite, figures, codes)
    return codes.codes, figures


def _axis(name: str, values) -> np.ndarray:
    if name not in numeric_names():
        raise DesignError("invalid-parameter", f"{name!r} cannot be swept; pick one of "
                          f"{', '.join(numeric_names())}.", name)
    try:
        out = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise DesignError("invalid-parameter", f"The values of {name} must be numbers.",
                          name) from None
    if not 1 <= out.size <= MAX_AXIS:
        raise DesignError("invalid-parameter", f"Give 1 to {MAX_AXIS} values of {name}.", name)
    if not np.isfinite(out).all():
        raise DesignError("invalid-parameter", f"The values of {name} must be finite.", name)
    return out


def axis_values(name: str, count: int) -> np.ndarray:
    """`count` evenly spaced values over a parameter's whole range."""
    rng = parameter_range(name)
    return np.linspace(rng.min, rng.max, count)
