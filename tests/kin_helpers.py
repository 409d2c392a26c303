"""Independent checks of a `Cycle`, used by the kinematics tests (no solver code reused)."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from app.kinematics import Cycle, Design, joint_axes
from app.kinematics.design import parameter_choices, parameter_names, parameter_range


def apply(pose: np.ndarray, point: np.ndarray) -> np.ndarray:
    """(N, 4, 4) poses applied to a point (3,) -> (N, 3)."""
    return pose[:, :3, :3] @ point + pose[:, :3, 3]


def turn(pose: np.ndarray, vec: np.ndarray) -> np.ndarray:
    return pose[:, :3, :3] @ vec


def closure_residuals(cycle: Cycle) -> dict[str, float]:
    """Worst mismatch (mm or rad) of every joint over the cycle, from poses and axes alone.

    For each joint, the axis line as carried by each of its two bodies must be one line
    (direction and a point on it); the slide along it must be the reported slide; a revolute
    joint must not slide; the frame's rotation about c3 must be the flapping angle.
    """
    n = cycle.samples
    poses = dict(cycle.poses)
    poses["ground"] = np.broadcast_to(np.eye(4), (n, 4, 4))
    out: dict[str, float] = {}
    slides = {"c1": cycle.slides_mm[:, 0], "c2": cycle.slides_mm[:, 1],
              "c3": cycle.slides_mm[:, 2]}
    for name, axis in joint_axes(cycle.design).items():
        a, b = axis.bodies
        pa, pb = apply(poses[a], axis.point), apply(poses[b], axis.point)
        ua, ub = turn(poses[a], axis.direction), turn(poses[b], axis.direction)
        gap = pb - pa
        off_line = gap - (gap * ua).sum(-1, keepdims=True) * ua
        out[f"{name} direction"] = float(np.abs(ua - ub).max())
        out[f"{name} line"] = float(np.linalg.norm(off_line, axis=-1).max())
        along = (gap * ua).sum(-1)
        if name == "crank":
            out["crank slide"] = float(np.abs(along).max())
        else:
            # Reported slides: c1 rod on crank, c2 rod on frame, c3 frame on ground; the line
            # runs from the first body of the pair to the second, so c2 and c3 count backwards.
            sign = -1.0 if name in ("c2", "c3") else 1.0
            out[f"{name} slide"] = float(np.abs(sign * along - slides[name]).max())
    psi = np.radians(cycle.flap_deg)
    u3 = joint_axes(cycle.design)["c3"].direction
    rot = cycle.poses["frame"][:, :3, :3]
    expected = rotation(u3, psi)
    out["c3 angle"] = float(np.abs(rot - expected).max())
    return out


def rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about a unit axis, by Rodrigues written out independently."""
    x, y, z = axis
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def periodic_rate(values: np.ndarray, dt: float) -> np.ndarray:
    """Central difference over a periodic sequence (N, ...) with time step dt."""
    return (np.roll(values, -1, axis=0) - np.roll(values, 1, axis=0)) / (2 * dt)


def designs(reading: str | None = None, **fixed) -> st.SearchStrategy[Design]:
    """Any design the parameter ranges allow (rejected ones included)."""
    parts = {}
    for name in parameter_names():
        if name in fixed:
            value = fixed[name]
            parts[name] = value if isinstance(value, st.SearchStrategy) else st.just(value)
        elif name == "reading" and reading:
            parts[name] = st.just(reading)
        elif parameter_choices(name) is not None:
            parts[name] = st.sampled_from(parameter_choices(name))
        else:
            r = parameter_range(name)
            parts[name] = st.floats(r.min, r.max, allow_nan=False)
    return st.fixed_dictionaries(parts).map(_build).filter(lambda d: d is not None)


def _build(values: dict) -> Design | None:
    from app.kinematics import DesignError

    try:
        return Design(**values)
    except DesignError:
        return None


def workable_designs() -> st.SearchStrategy[Design]:
    """Designs drawn where most of them run: the spatial reading with twists near 90 deg,
    the hinge inclined beyond the tilt, a generous stroke; or the planar reading."""
    spatial = designs(
        reading="spatial", stroke_limit_mm=10.0,
        crank_radius_mm=st.floats(0.5, 3.0), rod_length_mm=st.floats(6.0, 20.0),
        twist_c1_c2_deg=st.floats(75.0, 105.0), twist_c2_c3_deg=st.floats(75.0, 105.0),
        hinge_angle_deg=st.floats(35.0, 90.0), c2_offset_mm=st.floats(-1.0, 2.0),
        frame_width_mm=st.floats(0.0, 3.0), hinge_offset_mm=st.floats(0.0, 2.0),
        rod_offset_mm=st.floats(0.0, 1.0))
    planar = designs(reading="planar", stroke_limit_mm=10.0, crank_radius_mm=st.floats(0.5, 3.0),
                     rod_length_mm=st.floats(6.0, 20.0), frame_width_mm=st.floats(0.0, 2.0),
                     rod_offset_mm=st.floats(0.0, 1.0))
    return st.one_of(spatial, spatial, planar)
