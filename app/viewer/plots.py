"""The four uPlot charts: their look (series, axes, units) and their data from a `Cycle`.

Each chart is a `PlotSpec`; the GUI builds one uPlot per spec once and afterwards only
reassigns `handle.data = spec.data(cycle)`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..kinematics import Cycle

BLUE, ORANGE, GREEN, PURPLE, GREY, RED = (
    "#2e70de", "#ec8a24", "#22a054", "#8e44ad", "#555", "#d62839")


@dataclass(frozen=True)
class PlotSpec:
    """One chart: title, uPlot series/axes/scales, and `data(cycle)` -> tuple of (N,) arrays.

    `compare`: the data columns (1-based, as in `data`) drawn again for a pinned reference.
    """

    title: str
    series: tuple[dict, ...]
    axes: tuple[dict, ...]
    data: Callable[[Cycle], tuple[np.ndarray, ...]]
    scales: dict | None = None
    compare: tuple[int, ...] = (1,)


def _line(label: str, color: str, scale: str = "y", dash: bool = False) -> dict:
    out = {"label": label, "stroke": color, "width": 2, "scale": scale}
    if dash:
        out["dash"] = (6, 4)
        out["width"] = 1.5
    return out


def _x_axis(label: str) -> dict:
    return {"label": label, "stroke": GREY}


def _y_axis(label: str, scale: str = "y", side: int = 3) -> dict:
    return {"label": label, "scale": scale, "side": side, "stroke": GREY, "size": 56}


def flap_data(cycle: Cycle) -> tuple[np.ndarray, ...]:
    """(crank angle deg, flapping angle deg), each (N,)."""
    return cycle.crank_deg, cycle.flap_deg


def tip_speed_data(cycle: Cycle) -> tuple[np.ndarray, ...]:
    """(time ms, |v|, vx, vy, vz in m/s) of the wing tip over one cycle, each (N,)."""
    v = cycle.wing_tip_velocity_m_s
    return (1e3 * cycle.time_s, np.linalg.norm(v, axis=1), v[:, 0], v[:, 1], v[:, 2])


def flap_rate_data(cycle: Cycle) -> tuple[np.ndarray, ...]:
    """(time ms, flapping rate rad/s, flapping acceleration krad/s^2), each (N,)."""
    return 1e3 * cycle.time_s, cycle.flap_rate_rad_s, 1e-3 * cycle.flap_accel_rad_s2


def slides_data(cycle: Cycle) -> tuple[np.ndarray, ...]:
    """(crank deg, c1, c2, c3 slides about their mid-travel mm, +limit/2, -limit/2), each (N,).

    A joint stays inside its stroke limit exactly when its curve stays between the two
    dashed lines: the stroke (max - min) is at most the limit.
    """
    s = cycle.slides_mm
    centred = s - 0.5 * (s.max(axis=0) + s.min(axis=0))
    half = np.full(cycle.samples, 0.5 * cycle.design.stroke_limit_mm)
    return (cycle.crank_deg, centred[:, 0], centred[:, 1], centred[:, 2], half, -half)


PLOTS: dict[str, PlotSpec] = {
    "flap": PlotSpec(
        "Flapping angle vs crank angle",
        ({"label": "crank (deg)"}, _line("flap angle (deg)", GREEN)),
        (_x_axis("crank angle (deg)"), _y_axis("flap angle (deg)")),
        flap_data),
    "tip_speed": PlotSpec(
        "Wing-tip speed over one cycle",
        ({"label": "t (ms)"}, _line("|v|", RED), _line("vx", BLUE), _line("vy", ORANGE),
         _line("vz", PURPLE)),
        (_x_axis("time (ms)"), _y_axis("velocity (m/s)")),
        tip_speed_data),
    "flap_rate": PlotSpec(
        "Flapping rate and acceleration",
        ({"label": "t (ms)"}, _line("rate (rad/s)", BLUE, "rate"),
         _line("accel (krad/s²)", ORANGE, "accel")),
        (_x_axis("time (ms)"), _y_axis("rate (rad/s)", "rate"),
         _y_axis("accel (krad/s²)", "accel", side=1)),
        flap_rate_data,
        scales={"rate": {"auto": True}, "accel": {"auto": True}}, compare=(1, 2)),
    "slides": PlotSpec(
        "Joint slides vs the stroke limit",
        ({"label": "crank (deg)"}, _line("c1", BLUE), _line("c2", ORANGE), _line("c3", GREEN),
         _line("+½ limit", RED, dash=True), _line("−½ limit", RED, dash=True)),
        (_x_axis("crank angle (deg)"), _y_axis("slide about mid-travel (mm)")),
        slides_data, compare=(1, 2, 3)),
}
