"""The GUI: every handle in one dataclass, built by `make_gui` on the shared `server.gui`.

Right (main) panel: the review notice (hidden unless in review mode), the status banner (the
one place a rejection is told), readouts, compare, playback, this browser's view controls,
share and export, then the design: preset, reset, reading, the lesson, and one folder of
sliders per parameter group. Left panel: the Plots tab (the trail legend, the stroke-plane
figure and the four plots), then one tab per `Panel` (Forces, Map, Analysis: built by the
viewer, `app.viewer.tabpanels`). Callbacks are attached by the viewer. Also here: how widget
values map to design values and back (`to_gui`, `from_gui`, the preset box), refusing what a
widget cannot hold with a `DesignError`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterator
from dataclasses import dataclass, fields, is_dataclass
from typing import Any

import numpy as np
import viser

from .. import compat
from ..export.names import equal_preset, nearest_preset
from ..kinematics import GROUPS, PRESETS, Design, DesignError
from ..kinematics.design import (
    check_value,
    parameter_choices,
    parameter_doc,
    parameter_group,
    parameter_label,
    parameter_names,
    parameter_range,
)
from .forces import ForcesHandles
from .panels import (
    CompareHandles,
    MapHandles,
    ShareHandles,
    SynthesisHandles,
    add_compare,
    add_share,
)
from .plots import PLOTS
from .tabs import tab_marker
from .text import legend_html, speed_note
from .typed import CHANNEL_LABEL

#: Playback slow motion on a log scale: the slider holds log10 of the factor (1x to 2000x).
SLOWDOWN_LOG10 = (0.0, 3.3, 0.05)
SLOWDOWN_MARKS = ((0.0, "1×"), (1.0, "10×"), (2.0, "100×"), (3.0, "1000×"))
PLOT_HEIGHT = 190
LEFT_PANEL_PX = 400
MAIN_PANEL_PX = 420
#: Decimals a number box shows beyond its step (rod length 9.6177 on a 0.01 step).
EXTRA_DIGITS = 2
MODIFIED = "modified from "
NAMING_CACHE = 64     # designs whose preset naming is kept (every update names it twice)

#: Slider label: words and unit, e.g. 'crank radius (mm)' (the core's one name-to-words map).
label = parameter_label


@dataclass
class GuiHandles:
    """Every shared GUI element of a viewer (one set per room, seen by all its browsers).

    The view controls (axes, trails, camera) are each browser's own: `ViewHandles`, built per
    browser by `add_view_controls` inside the `view` folder.
    """

    notice: viser.GuiMarkdownHandle
    status: viser.GuiHtmlHandle
    readouts: viser.GuiMarkdownHandle
    lesson: viser.GuiMarkdownHandle
    playing: viser.GuiCheckboxHandle
    crank_angle: viser.GuiSliderHandle
    slowdown: viser.GuiSliderHandle
    speed_note: viser.GuiMarkdownHandle
    view: viser.GuiFolderHandle
    preset: viser.GuiDropdownHandle
    reset: viser.GuiButtonHandle
    params: dict[str, viser.GuiInputHandle]
    legend: viser.GuiHtmlHandle
    stroke_plane: viser.GuiHtmlHandle
    plots: dict[str, viser.GuiUplotHandle]
    share: ShareHandles
    compare: CompareHandles
    left: viser.PanelHandle          # the left panel: Plots, then one tab per `Panel`
    typed: viser.GuiTextHandle      # hidden: what a number box could not read (app.viewer.typed)
    # Filled by the panels the viewer builds in their tabs (`app.viewer.tabpanels`):
    map: MapHandles | None = None
    synthesis: SynthesisHandles | None = None
    jacobian: viser.GuiMarkdownHandle | None = None
    forces: ForcesHandles | None = None


@dataclass
class ViewHandles:
    """One browser's own view controls (client-scoped: another browser has its own)."""

    show_axes: viser.GuiCheckboxHandle
    show_trails: viser.GuiCheckboxHandle
    frame_view: viser.GuiButtonHandle
    zoom_tips: viser.GuiButtonHandle

    def remove(self) -> None:
        for handle in (self.show_axes, self.show_trails, self.frame_view, self.zoom_tips):
            handle.remove()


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
    """A widget value as the design field holds it (inverse of `to_gui`); a value the widget
    cannot hold (text for a slider, an option the dropdown lacks) comes back as it is, for
    `widget_error` to refuse."""
    choices = parameter_choices(name)
    if choices is None:
        numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
        return float(value) if numeric else value
    return next((c for c in choices if to_gui(name, c) == value), value)


def widget_error(name: str, value: Any) -> DesignError | None:
    """Why design widget `name` cannot take `value` from a browser (None if it can): not a
    number, not an option, not finite, outside the slider's range."""
    try:
        check_value(name, from_gui(name, value))
    except DesignError as err:
        return err
    return None


def preset_from_gui(value: Any) -> str | None:
    """The preset a preset-box value names; None for the "modified from ..." entry.

    Raises:
        DesignError: `invalid-parameter` for a name that is no preset.
    """
    if isinstance(value, str) and value in PRESETS:
        return value
    if isinstance(value, str) and value.startswith(MODIFIED) and value[len(MODIFIED):] in PRESETS:
        return None
    raise DesignError("invalid-parameter", f"There is no preset {_shown(value)}; the presets "
                      f"are {', '.join(PRESETS)}.", "preset")


@functools.lru_cache(maxsize=NAMING_CACHE)
def preset_box(design: Design) -> tuple[str, tuple[str, ...]]:
    """(value, options) of the preset box for `design`: the preset it equals, or "modified
    from <the preset its share link starts from>" as an extra option."""
    name = equal_preset(design)
    if name is not None:
        return name, tuple(PRESETS)
    entry = MODIFIED + nearest_preset(design)
    return entry, (*PRESETS, entry)


@functools.lru_cache(maxsize=NAMING_CACHE)
def reset_target(design: Design) -> str:
    """The preset "Reset" goes to: the one the preset box names."""
    return equal_preset(design) or nearest_preset(design)


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def input_handles(handles: Any, buttons: bool = False) -> Iterator[viser.GuiInputHandle]:
    """Every input widget (and with `buttons`, every button) in a handle dataclass, its
    nested ones and dicts."""
    if isinstance(handles, viser.GuiButtonHandle):
        if buttons:
            yield handles
    elif isinstance(handles, viser.GuiInputHandle):
        yield handles
    elif isinstance(handles, dict):
        for value in handles.values():
            yield from input_handles(value, buttons)
    elif is_dataclass(handles) and not compat.is_gui_handle(handles):   # ours, not viser's
        for f in fields(handles):
            yield from input_handles(getattr(handles, f.name), buttons)


def resend_value(handle: viser.GuiInputHandle, client: viser.ClientHandle | None = None
                 ) -> None:
    """Queue the widget's value to every browser (or to `client` only) even if unchanged.

    viser skips assigning an unchanged value, and it re-broadcasts a browser's own change to
    every browser but that one; a browser whose change was refused, or whose throttled widget
    moved on meanwhile, shows another value until the server's is sent again.
    """
    # viser has no public "send again"
    message = compat.GuiUpdateMessage(compat.handle_uuid(handle),
                                      {"value": compat.handle_value(handle)})
    if client is None:
        compat.send_to_all(compat.handle_gui_api(handle), message)
    else:
        compat.send_to_client(client, message)


def make_gui(server: viser.ViserServer, design: Design, slowdown: float,
             link: str = "", invite: str = "") -> GuiHandles:
    """Build the whole shared GUI once, showing `design` (share link `link`, the room's
    address `invite`)."""
    gui = server.gui
    gui.configure_theme(control_width="large", show_share_button=False)
    gui.main_panel.dock_right()     # docked, so the 3D view is the free middle and frames it
    gui.main_panel.set_width(MAIN_PANEL_PX)
    notice = gui.add_markdown("", visible=False)
    status = gui.add_html("")
    typed = gui.add_text(CHANNEL_LABEL, "", hint="Written by the number boxes' script "
                         "(static/viewer-numbers.js); hidden.")
    with gui.add_folder("Readouts"):
        readouts = gui.add_markdown("")
    with gui.add_folder("Compare"):
        compare = add_compare(gui)
    with gui.add_folder("Playback"):
        playback = _playback(gui, design, slowdown)
    with gui.add_folder("View (this browser)") as view:
        pass
    with gui.add_folder("Share and export", expand_by_default=False):
        share = add_share(gui, link, invite)
    with gui.add_folder("Design"):
        value, options = preset_box(design)
        preset_h = gui.add_dropdown("preset", options, initial_value=value,
                                    hint="Load a named design (for everyone in this lab).")
        reset = gui.add_button(f"Reset to {reset_target(design)}", disabled=True,
                               hint="Back to the preset the box names.")
        params = {"reading": _param_input(gui, "reading", design.reading)}
        lesson_h = gui.add_markdown("")
    for group in GROUPS:
        with gui.add_folder(group.capitalize()):
            for name in _group_names(group):
                params[name] = _param_input(gui, name, getattr(design, name))
    left = _left_panel(gui)
    return GuiHandles(notice=notice, status=status, readouts=readouts, lesson=lesson_h,
                      **playback, view=view, preset=preset_h, reset=reset, params=params,
                      share=share, compare=compare, typed=typed, **left)


def add_view_controls(client: viser.ClientHandle, folder: viser.GuiFolderHandle
                      ) -> ViewHandles:
    """One browser's own view controls, inside the shared `folder` (only it sees them)."""
    gui = client.gui
    with folder:
        return ViewHandles(
            show_axes=gui.add_checkbox("Show joint axes", False,
                                       hint="Draw the crank, c1, c2 and c3 axis lines "
                                            "(in this browser)."),
            show_trails=gui.add_checkbox("Show tip trails", True,
                                         hint="Wing-tip and lever-tip paths over one cycle "
                                              "(in this browser)."),
            frame_view=gui.add_button("Frame the mechanism",
                                      hint="Point this browser's camera at the whole "
                                           "mechanism and its trails."),
            zoom_tips=gui.add_button("Zoom to the tips", color="gray",
                                     hint="Look at the tip trails face on, close up."),
        )


def slowdown_factor(log10_value: float) -> float:
    """The slow-motion factor of the slider's value (the slider holds its log10)."""
    return float(10.0 ** log10_value)


def slowdown_slider_value(factor: float) -> float:
    """The slider value (log10, on its step) nearest a slow-motion factor."""
    lo, hi, step = SLOWDOWN_LOG10
    value = round(math.log10(max(factor, 1.0)) / step) * step
    return float(min(hi, max(lo, round(value, 6))))


def _playback(gui: viser.GuiApi, design: Design, slowdown: float) -> dict[str, Any]:
    value = slowdown_slider_value(slowdown)
    return dict(
        playing=gui.add_checkbox("Playing", True, hint="Turn the crank (pause to scrub)."),
        crank_angle=gui.add_slider("crank angle (deg)", 0.0, 359.0, 1.0, 0.0, disabled=True,
                                   hint="Crank angle shown; it follows the animation. Pause "
                                        "to scrub."),
        slowdown=gui.add_slider("slow motion (log₁₀ ×)", *SLOWDOWN_LOG10, value,
                                marks=SLOWDOWN_MARKS,
                                hint="How many times slower than the real crank frequency "
                                     "the animation runs, on a log scale: 2 is 100× "
                                     "(38 Hz is too fast to see)."),
        speed_note=gui.add_markdown(speed_note(design, slowdown_factor(value))),
    )


def _group_names(group: str) -> list[str]:
    return [n for n in parameter_names() if n != "reading" and parameter_group(n) == group]


def _param_input(gui: viser.GuiApi, name: str, value: Any) -> viser.GuiInputHandle:
    choices = parameter_choices(name)
    if choices is not None:
        return gui.add_dropdown(label(name), tuple(to_gui(name, c) for c in choices),
                                initial_value=to_gui(name, value), hint=hint(name))
    rng = parameter_range(name)
    handle = gui.add_slider(label(name), float(rng.min), float(rng.max), float(rng.step),
                            float(value), hint=hint(name))
    handle.precision = number_digits(rng.step)
    return handle


def number_digits(step: float) -> int:
    """Decimals a parameter's number box shows: its step's, and `EXTRA_DIGITS` more."""
    text = f"{step:.10f}".rstrip("0")
    return len(text.split(".")[1]) + EXTRA_DIGITS


def _left_panel(gui: viser.GuiApi) -> dict[str, Any]:
    """The left panel with its first tab, the plots; the viewer adds one tab per panel."""
    panel = gui.add_panel()
    with panel.add_tab("Plots", viser.Icon.CHART_LINE):
        gui.add_html(tab_marker("Plots"))
        legend = gui.add_html(legend_html(1.0))
        stroke_plane = gui.add_html("")
        plots = {key: gui.add_uplot(
            tuple(np.zeros(2) for _ in spec.series), spec.series, title=spec.title,
            axes=spec.axes, scales={"x": {"time": False}, **(spec.scales or {})},
            height=PLOT_HEIGHT, legend={"show": True})
            for key, spec in PLOTS.items()}
    panel.dock_left()
    panel.set_width(LEFT_PANEL_PX)
    return dict(legend=legend, stroke_plane=stroke_plane, plots=plots, left=panel)
