"""The GUI: every handle in one dataclass, built by `make_gui` on the shared `server.gui`.

Right (main) panel: the review notice (hidden unless in review mode), the status banner,
readouts, compare, playback, share and export, then the design: preset, reset, reading, and
one folder of sliders per parameter group. Left panel, four tabs: the trail legend and the
four plots; the forces (`app.viewer.forces`); the sweep map; synthesis and the Jacobian.
Callbacks are attached by the viewer.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields, is_dataclass
from typing import Any

import numpy as np
import viser
from viser._messages import GuiUpdateMessage

from ..kinematics import GROUPS, PRESETS, Design
from ..kinematics.design import (
    parameter_choices,
    parameter_doc,
    parameter_group,
    parameter_names,
    parameter_range,
)
from .forces import ForcesHandles, add_forces
from .panels import (
    CompareHandles,
    MapHandles,
    ShareHandles,
    SynthesisHandles,
    add_compare,
    add_jacobian,
    add_map,
    add_share,
    add_synthesis,
)
from .plots import PLOTS
from .text import legend_html, lesson, speed_note

#: Labels where the field name alone reads badly; others are the name without its unit.
LABELS = {
    "crank_hz": "crank frequency", "c1_skew_deg": "c1 tilt azimuth",
    "twist_c1_c2_deg": "c1-c2 angle", "twist_c2_c3_deg": "c2-c3 angle",
}
UNIT_SUFFIXES = ("_mm", "_deg", "_hz", "_g_cm3", "_g_m2", "_g")
SLOWDOWN = (1.0, 2000.0, 1.0)   # playback slow-motion factor: min, max, step
PLOT_HEIGHT = 190
LEFT_PANEL_PX = 400


@dataclass
class GuiHandles:
    """Every GUI element of a viewer (shared by all browsers)."""

    notice: viser.GuiMarkdownHandle
    status: viser.GuiHtmlHandle
    readouts: viser.GuiMarkdownHandle
    lesson: viser.GuiMarkdownHandle
    playing: viser.GuiCheckboxHandle
    crank_angle: viser.GuiSliderHandle
    slowdown: viser.GuiSliderHandle
    speed_note: viser.GuiMarkdownHandle
    show_axes: viser.GuiCheckboxHandle
    show_trails: viser.GuiCheckboxHandle
    frame_view: viser.GuiButtonHandle
    preset: viser.GuiDropdownHandle
    reset: viser.GuiButtonHandle
    params: dict[str, viser.GuiInputHandle]
    group_errors: dict[str, viser.GuiHtmlHandle]
    legend: viser.GuiHtmlHandle
    plots: dict[str, viser.GuiUplotHandle]
    share: ShareHandles
    compare: CompareHandles
    map: MapHandles
    synthesis: SynthesisHandles
    jacobian: viser.GuiMarkdownHandle
    forces: ForcesHandles


def label(name: str) -> str:
    """Slider label: words and unit, e.g. 'crank radius (mm)'."""
    rng = parameter_range(name)
    words = LABELS.get(name)
    if words is None:
        stem = next((name[: -len(s)] for s in UNIT_SUFFIXES if name.endswith(s)), name)
        words = stem.replace("_", " ")
    return f"{words} ({rng.unit})" if rng else words


def hint(name: str) -> str:
    """Slider hint: the field's docstring and its range with units."""
    rng = parameter_range(name)
    text = parameter_doc(name)
    return f"{text} Range {rng.min:g} to {rng.max:g} {rng.unit}." if rng else text


def to_gui(name: str, value: Any) -> Any:
    """A design value as its widget holds it (dropdowns hold text, e.g. branch '+1')."""
    if parameter_choices(name) is None:
        return float(value)
    return f"{value:+d}" if isinstance(value, int) else str(value)


def from_gui(name: str, value: Any) -> Any:
    """A widget value as the design field holds it (inverse of `to_gui`)."""
    choices = parameter_choices(name)
    if choices is None:
        return float(value)
    return next(c for c in choices if to_gui(name, c) == value)


def input_handles(handles: Any) -> Iterator[viser.GuiInputHandle]:
    """Every input widget (not buttons) in a handle dataclass, its nested ones and dicts."""
    if isinstance(handles, viser.GuiInputHandle):
        if not isinstance(handles, viser.GuiButtonHandle):
            yield handles
    elif isinstance(handles, dict):
        for value in handles.values():
            yield from input_handles(value)
    elif is_dataclass(handles) and not hasattr(handles, "_impl"):   # ours, not a viser handle
        for f in fields(handles):
            yield from input_handles(getattr(handles, f.name))


def resend_value(handle: viser.GuiInputHandle) -> None:
    """Queue the widget's value to every browser even if unchanged (viser skips assigning an
    unchanged value, but a browser whose change was refused shows another one)."""
    impl = handle._impl    # viser has no public "send again"
    impl.gui_api._websock_interface.queue_message(
        GuiUpdateMessage(impl.uuid, {"value": impl.value}))


def make_gui(server: viser.ViserServer, design: Design, slowdown: float,
             preset: str = "paper-prototype", link: str = "") -> GuiHandles:
    """Build the whole GUI once, showing `design` (share link `link`); returns its handles."""
    gui = server.gui
    gui.configure_theme(control_width="medium", show_share_button=False)
    gui.main_panel.dock_right()     # docked, so the 3D view is the free middle and frames it
    notice = gui.add_markdown("", visible=False)
    status = gui.add_html("")
    with gui.add_folder("Readouts"):
        readouts = gui.add_markdown("")
    with gui.add_folder("Compare"):
        compare = add_compare(gui)
    with gui.add_folder("Playback"):
        playback = _playback(gui, design, slowdown)
    with gui.add_folder("Share and export", expand_by_default=False):
        share = add_share(gui, link)
    with gui.add_folder("Design"):
        preset_h = gui.add_dropdown("preset", tuple(PRESETS), initial_value=preset,
                                    hint="Load a named design (changes it for everyone).")
        reset = gui.add_button("Reset to preset", hint="Back to the selected preset.")
        params = {"reading": _param_input(gui, "reading", design.reading)}
        lesson_h = gui.add_markdown(lesson(design))
    group_errors = {}
    for group in GROUPS:
        with gui.add_folder(group.capitalize()):
            group_errors[group] = gui.add_html("", visible=False)
            for name in _group_names(group):
                params[name] = _param_input(gui, name, getattr(design, name))
    left = _left_panel(gui, design)
    return GuiHandles(notice=notice, status=status, readouts=readouts, lesson=lesson_h,
                      **playback, preset=preset_h, reset=reset, params=params,
                      group_errors=group_errors, share=share, compare=compare, **left)


def _playback(gui: viser.GuiApi, design: Design, slowdown: float) -> dict[str, Any]:
    return dict(
        playing=gui.add_checkbox("Playing", True, hint="Turn the crank (pause to scrub)."),
        crank_angle=gui.add_slider("crank angle (deg)", 0.0, 359.0, 1.0, 0.0, disabled=True,
                                   hint="Crank angle to show; pause the animation to scrub."),
        slowdown=gui.add_slider("slow motion (×)", *SLOWDOWN, slowdown,
                                hint="How many times slower than the real crank frequency "
                                     "the animation runs (38 Hz is too fast to see)."),
        speed_note=gui.add_markdown(speed_note(design, slowdown)),
        show_axes=gui.add_checkbox("Show joint axes", False,
                                   hint="Draw the crank, c1, c2 and c3 axis lines."),
        show_trails=gui.add_checkbox("Show tip trails", True,
                                     hint="Wing-tip and lever-tip paths over one cycle."),
        frame_view=gui.add_button("Frame the mechanism",
                                  hint="Point every camera at the whole mechanism."),
    )


def _group_names(group: str) -> list[str]:
    return [n for n in parameter_names() if n != "reading" and parameter_group(n) == group]


def _param_input(gui: viser.GuiApi, name: str, value: Any) -> viser.GuiInputHandle:
    choices = parameter_choices(name)
    if choices is not None:
        return gui.add_dropdown(label(name), tuple(to_gui(name, c) for c in choices),
                                initial_value=to_gui(name, value), hint=hint(name))
    rng = parameter_range(name)
    return gui.add_slider(label(name), float(rng.min), float(rng.max), float(rng.step),
                          float(value), hint=hint(name))


def _left_panel(gui: viser.GuiApi, design: Design) -> dict[str, Any]:
    """Tabs of the left panel: plots, sweep map, analysis (synthesis and Jacobian)."""
    panel = gui.add_panel()
    with panel.add_tab("Plots", viser.Icon.CHART_LINE):
        legend = gui.add_html(legend_html(1.0))
        plots = {key: gui.add_uplot(
            tuple(np.zeros(2) for _ in spec.series), spec.series, title=spec.title,
            axes=spec.axes, scales={"x": {"time": False}, **(spec.scales or {})},
            height=PLOT_HEIGHT, legend={"show": True})
            for key, spec in PLOTS.items()}
    with panel.add_tab("Forces", viser.Icon.FEATHER):     # app.viewer.forces
        forces = add_forces(gui)
    with panel.add_tab("Map", viser.Icon.GRID_DOTS):
        map_h = add_map(gui, label)
    with panel.add_tab("Analysis", viser.Icon.MATH_FUNCTION):
        with gui.add_folder("Synthesis: target amplitude"):
            synthesis = add_synthesis(gui, design, label)
        with gui.add_folder("Jacobian of the serial chain"):
            jacobian = add_jacobian(gui)
    panel.dock_left()
    panel.set_width(LEFT_PANEL_PX)
    return dict(legend=legend, plots=plots, map=map_h, synthesis=synthesis, jacobian=jacobian,
                forces=forces)
