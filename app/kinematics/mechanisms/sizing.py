"""Every mechanism sized to one target peak-to-peak, and its amplitude under manufacturing error.

Synthesis changes one named dimension per mechanism (`SIZED_BY`), the rest from its preset
(same wing, drive and materials): the peak-to-peak over that dimension's whole slider range is
evaluated at once by the batched kernels, a bracket around the target is found and bisected to
1e-12 mm; a target outside what the range reaches is reported with the span it does reach.

The spread: every length of the mechanism off by a uniform error in +-`tolerance_mm` (10^4
samples, a fixed seed, through the same batched kernels: the R-C-C-C's vectorised loop
pipeline, the planar mechanisms' closed forms). Lengths are kept inside their slider ranges
(an offset whose nominal is 0 is only ever made larger). The slider-crank's lever pivot stays
above the middle of its slider's travel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..design import Design, batch_of, parameter_range, parameter_words
from ..errors import DesignError
from . import FLAP_PP_BATCH, MECHANISMS, TITLES
from .common import field_range

#: mechanism -> the one dimension synthesis changes.
SIZED_BY = {
    "rccc": "rod_length_mm", "four-bar": "rocker_mm", "scotch-yoke": "lever_arm_mm",
    "slider-crank": "lever_arm_mm", "slotted-lever": "pivot_distance_mm",
}
#: The R-C-C-C's lengths that manufacturing error touches.
RCCC_LENGTHS = ("crank_radius_mm", "rod_length_mm", "c2_offset_mm", "rod_offset_mm",
                "frame_width_mm", "hinge_offset_mm", "lever_length_mm")
PROTOTYPE_PP_DEG = 17.945251164722738    # 2 asin(1.5 / hypot(1.5, 9.5)), the paper's 18 deg
TARGET_RANGE_DEG = (1.0, 120.0)
GRID = 801
RCCC_SAMPLES = 36
SPREAD_SAMPLES = 10_000
TOLERANCE_MM = 0.05


def _range(name: str, parameter: str):
    return parameter_range(parameter) if name == "rccc" else \
        field_range(MECHANISMS[name], parameter)


def flap_pp_many(name: str, base: Any, overrides: dict[str, np.ndarray]) -> np.ndarray:
    """Peak-to-peak (deg, (M,)) of `base` with some lengths replaced by (M,) arrays; NaN
    where that design is rejected."""
    if name == "rccc":
        from ..solver import crank_angles, evaluate

        batch = batch_of(base, **overrides)
        ev = evaluate(batch, crank_angles(RCCC_SAMPLES), accelerations=False, poses=False)
        pp = np.degrees(ev.figures.psi_max - ev.figures.psi_min)
        return np.where(ev.codes == 0, pp, np.nan)
    size = max(np.size(v) for v in overrides.values())
    values = {k: np.full(size, float(v)) for k, v in base.as_dict().items()
              if isinstance(v, (int, float))}
    values.update({k: np.asarray(v, float).reshape(size) for k, v in overrides.items()})
    if name == "four-bar":
        return FLAP_PP_BATCH[name](values, base.branch)
    return FLAP_PP_BATCH[name](values)


@dataclass(frozen=True)
class Sizing:
    """One mechanism sized to a target: `design` reaches `flap_pp_deg` (the preset where the
    target is out of reach, `reached` False and `note` saying why)."""

    mechanism: str
    parameter: str
    value_mm: float
    design: Any
    flap_pp_deg: float
    reached: bool
    note: str | None
    reach_deg: tuple[float, float]

    def as_dict(self) -> dict[str, Any]:
        return {"mechanism": self.mechanism, "parameter": self.parameter,
                "value_mm": self.value_mm, "flap_pp_deg": self.flap_pp_deg,
                "reached": self.reached, "note": self.note,
                "reach_deg": list(self.reach_deg)}


def check_target(target_pp_deg: float) -> None:
    lo, hi = TARGET_RANGE_DEG
    if isinstance(target_pp_deg, bool) or not isinstance(target_pp_deg, (int, float)) \
            or not math.isfinite(target_pp_deg) or not lo <= target_pp_deg <= hi:
        raise DesignError("invalid-parameter", f"The target peak-to-peak must be a number from "
                          f"{lo:g} to {hi:g} deg, not {target_pp_deg!r}.", "target_pp_deg")


def size_to(name: str, target_pp_deg: float = PROTOTYPE_PP_DEG, base: Any = None) -> Sizing:
    """Size mechanism `name` (from `base`, default its preset) to `target_pp_deg` by its
    `SIZED_BY` dimension."""
    check_target(target_pp_deg)
    base = MECHANISMS[name]() if base is None else base
    parameter = SIZED_BY[name]
    rng = _range(name, parameter)
    grid = np.linspace(rng.min, rng.max, GRID)
    pp = flap_pp_many(name, base, {parameter: grid})
    ok = np.isfinite(pp)
    reach = (float(np.min(pp[ok])), float(np.max(pp[ok]))) if ok.any() else (math.nan,) * 2
    gap = pp - target_pp_deg
    brackets = np.flatnonzero(ok[:-1] & ok[1:] & (np.sign(gap[:-1]) != np.sign(gap[1:])))
    if len(brackets) == 0:
        words = parameter_words(parameter)
        note = (f"The {TITLES[name]} cannot reach {target_pp_deg:.2f} deg by its {words} alone: "
                f"from {rng.min:g} to {rng.max:g} {rng.unit} it swings {reach[0]:.2f} to "
                f"{reach[1]:.2f} deg." if ok.any() else
                f"The {TITLES[name]} cannot move anywhere in its {words} range.")
        return Sizing(name, parameter, float(getattr(base, parameter)), base,
                      float(flap_pp_many(name, base, {parameter: np.array(
                          [getattr(base, parameter)])})[0]), False, note, reach)
    nominal = float(getattr(base, parameter))
    k = int(brackets[np.argmin(np.abs(grid[brackets] - nominal))])   # nearest the preset
    lo, hi, g_lo = grid[k], grid[k + 1], gap[k]
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        g = flap_pp_many(name, base, {parameter: np.array([mid])})[0] - target_pp_deg
        if not np.isfinite(g) or np.sign(g) == np.sign(g_lo):
            lo, g_lo = mid, g if np.isfinite(g) else g_lo
        else:
            hi = mid
        if hi - lo < 1e-12:
            break
    value = 0.5 * (lo + hi)
    design = base.replace(**{parameter: value})
    return Sizing(name, parameter, value, design,
                  float(flap_pp_many(name, design, {parameter: np.array([value])})[0]),
                  True, None, reach)


def lengths_of(name: str) -> tuple[str, ...]:
    return RCCC_LENGTHS if name == "rccc" else MECHANISMS[name].lengths()


@dataclass(frozen=True)
class Spread:
    """Peak-to-peak under manufacturing error: its 5th, 50th and 95th percentiles (deg) and
    the share of samples that could not be assembled or turned."""

    p5_deg: float
    p50_deg: float
    p95_deg: float
    rejected_share: float
    samples: int
    tolerance_mm: float


def amplitude_spread(name: str, design: Any, samples: int = SPREAD_SAMPLES,
                     tolerance_mm: float = TOLERANCE_MM, seed: int = 18) -> Spread:
    """Every length of `design` off by uniform +-`tolerance_mm`, `samples` times at once."""
    rng = np.random.default_rng(seed)
    overrides = {}
    for length in lengths_of(name):
        bounds = _range(name, length)
        value = float(getattr(design, length))
        overrides[length] = np.clip(value + rng.uniform(-tolerance_mm, tolerance_mm, samples),
                                    bounds.min, bounds.max)
    pp = flap_pp_many(name, design, overrides)
    ok = np.isfinite(pp)
    p5, p50, p95 = (np.percentile(pp[ok], [5, 50, 95]) if ok.any() else (math.nan,) * 3)
    return Spread(float(p5), float(p50), float(p95), float(1.0 - ok.mean()), samples,
                  tolerance_mm)


__all__ = ["SIZED_BY", "Sizing", "Spread", "size_to", "amplitude_spread", "flap_pp_many",
           "check_target", "PROTOTYPE_PP_DEG", "TARGET_RANGE_DEG", "Design"]
