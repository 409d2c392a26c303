"""The exploration panels' behaviour: sweep map and synthesis (their tabs, and the Jacobian:
`app.viewer.tabpanels`).

Each panel reads the shared design when asked and writes only its own widgets. The sweep map
runs in a `LatestJob` (one computation at a time, the newest request wins),
never in a GUI callback; a synthesis is quick enough (a closed form, or a bisection of a
few ms) to run in the callback's own pool thread.

A live map follows the design: when a parameter other than its two axes changes, the same
grid is computed again around the new design, letting a running computation finish first
(so a dragged slider repaints the map as it goes) and dropping requests that waited. A click
on a cell comes back as the pick input's value and makes that cell the design.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .. import compat
from ..forces.sweep import FORCE_QUANTITIES, force_sweep
from ..kinematics import Design, DesignError
from ..kinematics.analysis import SYNTHESIS_PARAMETERS, Proposal, synthesize
from ..kinematics.design import numeric_names, parameter_range
from ..kinematics.sweep import SweepMap, sweep
from ..rooms import Room
from .analysis import proposal_markdown
from .jobs import LatestJob
from .mapview import QUANTITIES, map_html, marker_html, parse_pick, png_uri
from .panels import MapAxisHandles, MapHandles, SynthesisHandles
from .updates import assign

PROGRESS_EVERY_S = 0.05      # progress bar updates at most this often while a map runs


@dataclass(frozen=True)
class MapRequest:
    """One map to compute: the base design, the two axes' values and the grid's number.

    `grid` numbers the axes (parameters and values): a live recompute keeps it, so a click
    on a map drawn a moment ago still names the same cell.
    """

    base: Design
    x_param: str
    x_values: np.ndarray
    y_param: str
    y_values: np.ndarray
    grid: int = 0
    live: bool = False
    forces: bool = False     # a `ForceMap` (lift-to-weight, motor torque and power) too

    def around(self, design: Design, forces: bool | None = None) -> MapRequest:
        """The same grid around `design` (a live recompute), with forces if asked."""
        return MapRequest(design, self.x_param, self.x_values, self.y_param, self.y_values,
                          self.grid, live=True,
                          forces=self.forces if forces is None else forces)

    def off_axes(self, design: Design) -> Design:
        """`design` with this map's two parameters set as in the base: what the map depends
        on (two designs with the same `off_axes` have the same map)."""
        return design.replace(**{n: getattr(self.base, n) for n in (self.x_param, self.y_param)})


class MapPanel:
    """The sweep-map tab: reads its widgets, computes in the background, draws the figure,
    follows the design when live, turns a click into a design."""

    def __init__(self, handles: MapHandles, shared: Room,
                 label_of: Callable[[str], str], flush: Callable[[], None] = lambda: None):
        self.h, self._shared, self._label_of, self._flush = handles, shared, label_of, flush
        self._names = {label_of(n): n for n in numeric_names()}
        self.map: SweepMap | None = None
        self.request: MapRequest | None = None      # what self.map was computed for
        self._asked: MapRequest | None = None       # the newest request submitted
        self._grids = 0
        self._uri: tuple[str, str] | None = None      # (quantity, PNG data URI) of self.map
        self._last_progress = 0.0
        self._computing_since = 0.0                    # worker thread only
        self._marker_lock = threading.Lock()
        self.job = LatestJob(self._compute, self._deliver,
                             name=f"flaplab-sweep-map room {shared.id}")

    # widgets -> request
    def quantity(self) -> str:
        return next(q for q, (name, _, _) in QUANTITIES.items()
                    if name == self.h.quantity.value)

    def reset_axis(self, axis: MapAxisHandles) -> None:
        """A newly picked parameter: its whole range, with its bounds and step."""
        rng = parameter_range(self._names[axis.param.value])
        for handle, value in ((axis.low, rng.min), (axis.high, rng.max)):
            handle.min, handle.max, handle.step = rng.min, rng.max, rng.step
            handle.value = float(value)

    def compute(self) -> None:
        """Queue a map of the widgets' grid around the shared design (abandoning any older)."""
        try:
            request = self._request()
        except DesignError as err:
            self.h.status.content = f"**Cannot compute ({err.reason})**: {err.message}"
            return
        self.h.progress.value = 0.0
        self.h.progress.animated = True
        self.h.status.content = (f"Computing {request.x_values.size} x "
                                 f"{request.y_values.size} designs...")
        self._submit(request, supersede=True)

    def _request(self) -> MapRequest:
        x, y = self.h.x, self.h.y
        x_param, y_param = self._names[x.param.value], self._names[y.param.value]
        if x_param == y_param:
            raise DesignError("invalid-parameter", "Pick two different parameters.", y_param)
        self._grids += 1
        return MapRequest(self._shared.design, x_param, _values(x, x_param), y_param,
                          _values(y, y_param), self._grids,
                          forces=self.quantity() in FORCE_QUANTITIES)

    def _submit(self, request: MapRequest, supersede: bool) -> None:
        self._asked = request
        self.job.submit(request, supersede=supersede)

    # the design changed
    def on_design(self, design: Design) -> None:
        """Move the ring to `design`; if live and the map depends on what changed, compute
        the same grid around `design` (without abandoning a computation under way)."""
        if self.map is None:
            return
        self._show_marker()
        asked = self._asked
        if (self.h.live.value and asked is not None
                and asked.off_axes(design) != asked.off_axes(asked.base)):
            self._submit(asked.around(design), supersede=False)

    def set_live(self, live: bool) -> None:
        """Live ticked: bring the map up to the design at once; unticked: just say so."""
        if live:
            self.on_design(self._shared.design)
        elif self.map is not None:
            self._show_marker()

    def pick(self, text: str) -> dict[str, float] | None:
        """The design change a click on the map asks for ({x_param: x, y_param: y}), or None
        when `text` is not a pick of the map's current grid (e.g. a click on a map that a
        new Compute has since replaced)."""
        found = parse_pick(text)
        req = self.request
        if found is None or req is None or self.map is None:
            return None
        grid, ix, iy = found
        if grid != req.grid or not (0 <= ix < req.x_values.size and 0 <= iy < req.y_values.size):
            return None
        return {req.x_param: float(req.x_values[ix]), req.y_param: float(req.y_values[iy])}

    # background
    def _compute(self, req: MapRequest, check: Callable[[], None]) -> SweepMap:
        self._computing_since = time.perf_counter()

        def progress(done: int, total: int) -> None:
            check()
            if not req.live:
                self._show_progress(done, total)

        run = force_sweep if req.forces else sweep
        return run(req.base, req.x_param, req.x_values, req.y_param, req.y_values,
                   progress=progress)

    def _show_progress(self, done: int, total: int) -> None:
        now = time.perf_counter()
        if done < total and now - self._last_progress < PROGRESS_EVERY_S:
            return
        self._last_progress = now
        self.h.progress.value = 100.0 * done / total
        self.h.status.content = f"Computing: {done} of {total} designs..."

    def _deliver(self, req: MapRequest, result: SweepMap | DesignError | ValueError) -> None:
        assign(self.h.progress, animated=False)
        if not isinstance(result, SweepMap):
            self.h.progress.value = 0.0
            self.h.status.content = f"**Cannot compute**: {result}"
            return
        self.map, self.request, self._uri = result, req, None
        assign(self.h.progress, value=100.0)
        cells = result.reason.size
        rejected = int((result.reason != "").sum())
        what = "Live" if req.live else "Done"
        self.h.status.content = (f"{what}: {cells} designs in "
                                 f"{time.perf_counter() - self._computing_since:.2f} s; "
                                 f"{100 * rejected / cells:.0f} % rejected.")
        self.redraw()
        self._flush()          # now, not at the end of viser's send window
        self.on_design(self._shared.design)    # the design moved on meanwhile: follow it

    # figure
    def redraw(self) -> None:
        """Draw the map (if any) in the chosen quantity, and the ring on the design."""
        if self.map is None:
            return
        quantity = self.quantity()
        if not hasattr(self.map, quantity):
            if self.h.live.value and self.request is not None:     # compute them, same grid
                self.h.status.content = "Computing the forces of this map..."
                self._submit(self.request.around(self._shared.design, forces=True), True)
                return
            self.h.status.content = (f"This map has no forces: **Compute map** again to "
                                     f"colour it by {QUANTITIES[quantity][0]}.")
            return
        if self._uri is None or self._uri[0] != quantity:
            self._uri = (quantity, png_uri(self.map, quantity))
        self.h.figure.content = map_html(self.map, quantity, self._label_of,
                                         self.request.grid, compat.handle_uuid(self.h.pick),
                                         self._uri[1])
        self._show_marker()

    def _show_marker(self) -> None:
        """The ring on the shared design, read under a lock: a map delivered by the worker
        and a design applied meanwhile must not leave an older design's ring last."""
        with self._marker_lock:
            assign(self.h.marker, content=marker_html(
                self.map, self._shared.design, self._label_of, compat.handle_uuid(self.h.pick),
                self.h.live.value))

    def stop(self) -> None:
        self.job.stop()


def _values(axis: MapAxisHandles, name: str) -> np.ndarray:
    low, high, cells = float(axis.low.value), float(axis.high.value), int(axis.cells.value)
    if not low < high:
        raise DesignError("invalid-parameter", f"The range of {name} must go from a lower to "
                          f"a higher value (from {low:g} to {high:g}).", name)
    return np.linspace(low, high, cells)


class SynthesisPanel:
    """Propose the rod length or crank radius for a target amplitude; apply on request."""

    def __init__(self, handles: SynthesisHandles, shared: Room,
                 label_of: Callable[[str], str]):
        self.h, self._shared = handles, shared
        self._names = {label_of(n): n for n in SYNTHESIS_PARAMETERS}
        self._words = {n: label_of(n).split(" (")[0] for n in SYNTHESIS_PARAMETERS}
        self.base: Design | None = None          # the design the proposal was made for
        self.proposal: Proposal | None = None

    def propose(self) -> Proposal | DesignError:
        h, base = self.h, self._shared.design
        parameter = self._names[h.parameter.value]
        hinge = float(h.hinge.value) if h.set_hinge.value else None
        try:
            result: Proposal | DesignError = synthesize(base, float(h.target.value), parameter,
                                                        hinge)
        except DesignError as err:
            result = err
        self.base, self.proposal = base, result if isinstance(result, Proposal) else None
        h.result.content = proposal_markdown(result, float(getattr(base, parameter)),
                                             self._words[parameter])
        h.apply.disabled = self.proposal is None
        return result

    def apply(self) -> DesignError | None:
        """Make the proposed design the shared one (if the design has not changed since)."""
        if self.proposal is None:
            return None
        if self._shared.design != self.base:
            self._stale()
            return None
        _, err = self._shared.try_propose(self.proposal.design, source="synthesis")
        if err is not None:
            self.h.result.content = f"**Not applied ({err.reason})**: {err.message}"
        return err

    def on_design(self, design: Design) -> None:
        """A new shared design: a proposal made for another design can no longer apply."""
        if self.proposal is None or design == self.base:
            return
        if design == self.proposal.design:
            words = self._words[self.proposal.parameter]
            self.h.result.content = f"Applied: **{words} = {self.proposal.value:.4f}**."
            self.proposal = None
            self.h.apply.disabled = True
            return
        self._stale()

    def _stale(self) -> None:
        self.proposal = None
        self.h.apply.disabled = True
        self.h.result.content = "The design changed after this proposal: **Propose** again."
