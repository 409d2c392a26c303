"""A failing design shown failing: what it does wrong, in words and drawn on the mechanism.

A design that turns through a full cycle but fails a requirement comes from the core as a
`Cycle` with `failures` (`solve(design, require=False)`, docs/model.md section 6): the
viewer animates how it really moves and says plainly that it cannot flap. A stroke beyond
the limit is drawn on the joint at fault: its sleeve turns red, and a red bar beside it spans
the travel the joint would need, with black end stops at the stroke it has (centred on
mid-travel).

Scene nodes (mm, children of the body that carries the joint's axis, so they ride with it):
    /mechanism/<body>/failure_<joint>/travel, /stops, /label
"""

from __future__ import annotations

import numpy as np
import viser

from ..kinematics import Cycle, DesignError, joint_axes
from ..meshes import PARTS
from ..parts import SLEEVE_OUTER
from .scene import instance_color, placed_parts
from .updates import assign_array

FAILURE_RED = (214, 30, 40)
STOP_COLOR = (20, 20, 20)
BAR_CLEARANCE_MM = SLEEVE_OUTER + 0.6      # beside the sleeve, not inside it
STOP_HALF_MM = 0.45
JOINTS = ("c1", "c2", "c3")
#: The body each joint's axis rides on (the outer body of the sliding pair).
AXIS_BODY = {"c1": "crank", "c2": "rod", "c3": "ground"}

#: What the animation shows for each failure, in the status banner.
SHOWN = {
    "no-flapping": "The animation shows how it really moves: the frame shuttles along c3 "
                   "without turning.",
    "output-rotates": "The animation shows how it really moves: the frame spins right round "
                      "with the crank.",
    "stroke-exceeded": "The animation shows the motion it would need: joint {joint} in red, "
                       "its travel as a red bar past its black end stops.",
}


def failures_of(cycle: Cycle) -> tuple[DesignError, ...]:
    """The requirements `cycle`'s design fails (empty for an accepted design)."""
    return tuple(getattr(cycle, "failures", ()) or ())


def failed_joint(err: DesignError, cycle: Cycle) -> str:
    """The joint a stroke-exceeded failure blames: the core's `err.joint`, or else the joint
    that uses most of its stroke."""
    joint = getattr(err, "joint", None)
    if joint in JOINTS:
        return joint
    strokes = np.asarray(cycle.summary.slide_stroke_mm)
    return JOINTS[int(np.argmax(strokes))]


def shown_sentence(err: DesignError, cycle: Cycle) -> str:
    """What the animation shows of failure `err`."""
    return SHOWN.get(err.reason, "").format(joint=failed_joint(err, cycle))


class FailureOverlay:
    """The red marks of a failing design on the scene; `show(cycle)` after each new cycle."""

    def __init__(self, server: viser.ViserServer,
                 meshes: dict[tuple[str, str], viser.BatchedMeshHandle]):
        self._server = server
        self._meshes = meshes          # the scene's handles by (part, shape) (shared dict)
        self._nodes: list[viser.SceneNodeHandle] = []
        self._red: list[str] = []
        self.joints: tuple[str, ...] = ()

    def show(self, cycle: Cycle) -> None:
        """Mark the joints `cycle` overruns (and clear the marks of the previous cycle); the
        same joints as before are marked again in place (new points and words, no new
        nodes: a drag through failing designs)."""
        joints = tuple(dict.fromkeys(failed_joint(e, cycle) for e in failures_of(cycle)
                                     if e.reason == "stroke-exceeded"))
        if joints and joints == self.joints and len(self._nodes) == 3 * len(joints):
            for k, joint in enumerate(joints):
                self._move(self._nodes[3 * k:3 * k + 3], joint, cycle)
            return
        self.clear()
        for joint in joints:
            self._mark(joint, cycle)
        self.joints = joints

    def _move(self, nodes: list, joint: str, cycle: Cycle) -> None:
        travel, stops = travel_segments(cycle, joint)
        line, ends, label = nodes
        assign_array(line, "points", travel)
        assign_array(ends, "points", stops)
        assign_array(label, "position", np.asarray(travel[0, 1], float))
        text = _needs(cycle, joint)
        if label.text != text:
            label.text = text

    def clear(self) -> None:
        for node in self._nodes:
            node.remove()
        self._nodes = []
        for name in self._red:
            self._paint(name, PARTS[name][2])
        self._red, self.joints = [], ()

    def _paint(self, part: str, color: tuple[int, int, int]) -> bool:
        """Colour every mesh of `part`; whether it has any."""
        handles = [h for (name, _), h in self._meshes.items() if name == part]
        for handle in handles:
            handle.batched_colors = instance_color(color)
        return bool(handles)

    def _mark(self, joint: str, cycle: Cycle) -> None:
        sleeve = f"{joint}_sleeve"
        if self._paint(sleeve, FAILURE_RED):
            self._red.append(sleeve)
        travel, stops = travel_segments(cycle, joint)
        base = f"/mechanism/{AXIS_BODY[joint]}/failure_{joint}"
        scene = self._server.scene
        self._nodes += [
            scene.add_line_segments(f"{base}/travel", travel, FAILURE_RED, thickness=7.0,
                                    thickness_units="screen"),
            scene.add_line_segments(f"{base}/stops", stops, STOP_COLOR, thickness=4.0,
                                    thickness_units="screen"),
            scene.add_label(f"{base}/label", _needs(cycle, joint), position=travel[0, 1]),
        ]


def _needs(cycle: Cycle, joint: str) -> str:
    """The words beside an overrun joint: the stroke it needs and the one it has."""
    stroke = float(np.ptp(cycle.slides_mm[:, JOINTS.index(joint)]))
    return f"{joint}: needs {stroke:.2f} mm, has {cycle.design.stroke_limit_mm:g} mm"


def travel_segments(cycle: Cycle, joint: str) -> tuple[np.ndarray, np.ndarray]:
    """(travel (1, 2, 3), end stops (2, 2, 3)) mm at the reference, beside the joint's sleeve.

    The travel spans the joint's slide over the cycle (min to max, relative to the
    reference) along its axis; the stops sit at mid-travel +- half the stroke limit.
    """
    design = cycle.design
    axis = joint_axes(design)[joint]
    u = np.asarray(axis.direction, float)
    centre = placed_parts(design)[0][f"{joint}_sleeve"].vertices.mean(axis=0)
    side = np.array([0.0, 0.0, 1.0]) - u[2] * u     # above the sleeve, across its axis
    if np.linalg.norm(side) < 0.3:                  # a steep axis: step aside instead
        side = np.cross(u, [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    origin = centre + BAR_CLEARANCE_MM * side
    slide = cycle.slides_mm[:, JOINTS.index(joint)]
    lo, hi = float(slide.min()), float(slide.max())
    mid, half = 0.5 * (lo + hi), 0.5 * design.stroke_limit_mm
    travel = np.array([[origin + lo * u, origin + hi * u]])
    stops = np.array([[origin + s * u - STOP_HALF_MM * side, origin + s * u + STOP_HALF_MM * side]
                      for s in (mid - half, mid + half)])
    return travel, stops
