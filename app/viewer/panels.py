"""The design-tool panels: share and export, compare, sweep map, synthesis, Jacobian.

Builders of GUI elements and the dataclasses holding their handles (parts of `GuiHandles`);
callbacks are attached by the viewer.
"""

from __future__ import annotations

from dataclasses import dataclass

import viser

from .. import compat
from ..kinematics import Design
from ..kinematics.analysis import SYNTHESIS_PARAMETERS
from ..kinematics.design import numeric_names, parameter_range
from ..kinematics.sweep import MAX_AXIS
from .analysis import SYNTHESIS_HELP
from .compare import NO_REFERENCE
from .downloads import DOWNLOADS
from .mapview import QUANTITIES, hide_pick_css

#: x, y, cells per axis. A live map follows a dragged slider, so its default grid is one small
#: enough to repaint while the slider moves (60 x 60 with the compiled sweep; a 100 x 100 map
#: takes about twice as long); the times are in docs/benchmarks.md (bench_viewer.py). Up to
#: 200 x 200 can be asked.
MAP_DEFAULT = ("crank_radius_mm", "rod_length_mm", 60)
MAP_MAX_CELLS_PER_AXIS = min(200, MAX_AXIS)
JACOBIAN_HELP = "Pause the animation (or scrub) to evaluate it at another crank angle."


@dataclass
class ShareHandles:
    invite: viser.GuiTextHandle
    link: viser.GuiTextHandle
    downloads: dict[str, viser.GuiButtonHandle]


@dataclass
class CompareHandles:
    pin: viser.GuiButtonHandle
    clear: viser.GuiButtonHandle
    diffs: viser.GuiMarkdownHandle


@dataclass
class MapAxisHandles:
    param: viser.GuiDropdownHandle
    low: viser.GuiNumberHandle
    high: viser.GuiNumberHandle
    cells: viser.GuiNumberHandle


@dataclass
class MapHandles:
    """The Map tab. `figure` is the map (heavy, changes with the map), `marker` the ring and
    note (light, changes with the design), `pick` the hidden input a click writes into."""

    x: MapAxisHandles
    y: MapAxisHandles
    quantity: viser.GuiDropdownHandle
    live: viser.GuiCheckboxHandle
    compute: viser.GuiButtonHandle
    progress: viser.GuiProgressBarHandle
    status: viser.GuiMarkdownHandle
    figure: viser.GuiHtmlHandle
    marker: viser.GuiHtmlHandle
    pick: viser.GuiTextHandle


@dataclass
class SynthesisHandles:
    target: viser.GuiNumberHandle
    parameter: viser.GuiDropdownHandle
    set_hinge: viser.GuiCheckboxHandle
    hinge: viser.GuiNumberHandle
    propose: viser.GuiButtonHandle
    result: viser.GuiMarkdownHandle
    apply: viser.GuiButtonHandle


def add_share(gui: viser.GuiApi, link: str, invite: str = "") -> ShareHandles:
    """The two links (select and copy them) and one download button per file."""
    invite_h = gui.add_text("Invite to this room", invite, hint=(
        "Whoever opens this link joins this room, live: the same design and playback, and "
        "every change shows for everyone here. Edits here are put back."))
    link_h = gui.add_text("Share this design (a copy)", link, hint=(
        "Whoever opens this link gets a room of their own with a copy of this design; this "
        "room does not change. The link follows every change. Edits here are put back."))
    downloads = {kind: gui.add_button(d.label, hint=d.hint, color="gray")
                 for kind, d in DOWNLOADS.items()}
    return ShareHandles(invite_h, link_h, downloads)


def add_compare(gui: viser.GuiApi) -> CompareHandles:
    pin = gui.add_button("Pin as reference", hint="Keep the design shown now as the reference: "
                         "plots, trail and readouts then compare against it.")
    clear = gui.add_button("Clear reference", disabled=True, color="gray",
                           hint="Stop comparing.")
    return CompareHandles(pin, clear, gui.add_markdown(NO_REFERENCE))


def add_map(gui: viser.GuiApi, label_of) -> MapHandles:
    """Two axes (parameter, range, cells), the quantity, live, compute, progress, the figure,
    the ring and the (hidden) pick input."""
    x_name, y_name, cells = MAP_DEFAULT
    x = _map_axis(gui, "x", x_name, cells, label_of)
    y = _map_axis(gui, "y", y_name, cells, label_of)
    quantity = gui.add_dropdown("colour by", tuple(q[0] for q in QUANTITIES.values()),
                                hint="What the colours of accepted designs show.")
    live = gui.add_checkbox("Live", True, hint="Once a map exists, recompute it whenever "
                            "the design changes, while you drag a slider.")
    compute = gui.add_button("Compute map", hint="Solve every design of the grid (the "
                             "current design with x and y changed), in the background.")
    progress = gui.add_progress_bar(0.0, color="blue")
    status = gui.add_markdown("No map yet: pick two parameters and **Compute map**.")
    figure = gui.add_html("")
    marker = gui.add_html("")
    pick = gui.add_text("map pick", "", hint="Written by a click on the map (hidden).")
    marker.content = f"<style>{hide_pick_css(compat.handle_uuid(pick))}</style>"
    return MapHandles(x, y, quantity, live, compute, progress, status, figure, marker, pick)


def _map_axis(gui: viser.GuiApi, axis: str, name: str, cells: int, label_of) -> MapAxisHandles:
    rng = parameter_range(name)
    labels = tuple(label_of(n) for n in numeric_names())
    return MapAxisHandles(
        param=gui.add_dropdown(f"{axis} parameter", labels, initial_value=label_of(name),
                               hint=f"The parameter along the map's {axis} axis."),
        low=gui.add_number(f"{axis} from", float(rng.min), min=rng.min, max=rng.max,
                           step=rng.step, hint="Lowest value swept."),
        high=gui.add_number(f"{axis} to", float(rng.max), min=rng.min, max=rng.max,
                            step=rng.step, hint="Highest value swept."),
        cells=gui.add_number(f"{axis} cells", cells, min=2, max=MAP_MAX_CELLS_PER_AXIS, step=1,
                             hint=f"Grid points along {axis} (2 to {MAP_MAX_CELLS_PER_AXIS})."),
    )


def add_synthesis(gui: viser.GuiApi, design: Design, label_of) -> SynthesisHandles:
    gui.add_markdown(SYNTHESIS_HELP)
    hinge = parameter_range("hinge_angle_deg")
    return SynthesisHandles(
        target=gui.add_number("target p-p (deg)", 25.0, min=0.5, max=179.5, step=0.1,
                              hint="Peak-to-peak flapping angle to reach."),
        parameter=gui.add_dropdown("change", tuple(label_of(n) for n in SYNTHESIS_PARAMETERS),
                                   hint="The length the proposal changes."),
        set_hinge=gui.add_checkbox("also set hinge angle", False,
                                   hint="Propose for another hinge angle too."),
        hinge=gui.add_number("hinge angle (deg)", float(design.hinge_angle_deg),
                             min=hinge.min, max=hinge.max, step=hinge.step,
                             hint="Hinge angle of the proposal (when ticked)."),
        propose=gui.add_button("Propose", hint="Find the value that gives the target."),
        result=gui.add_markdown(""),
        apply=gui.add_button("Apply proposal", disabled=True,
                             hint="Make the proposed design the shared one."),
    )


def add_jacobian(gui: viser.GuiApi) -> viser.GuiMarkdownHandle:
    gui.add_markdown(JACOBIAN_HELP)
    return gui.add_markdown("")
