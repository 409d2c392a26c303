"""What was typed into a number box that the box itself cannot read: "abc", "", "1,7", "2e0".

viser's number boxes keep only a plain decimal (letters vanish, "1,7" becomes 17 and "2e0"
20, an empty box sends nothing), so the lab never heard of such text and the box could show
what the design is not. The page's script (static/viewer-numbers.js) keeps that text aside
as it is typed and, when the box is left, writes `{"uuid", "text", "nonce"}` into the hidden
"number typed" text input (`CHANNEL_LABEL`), which the browser sends like any widget change.
`handle_typed` reads it strictly: a number in Python's plain notation ("2e0" is 2) is
proposed like a value from the box itself; anything else ("1,7", "abc", an empty box) is
refused with a sentence that names what was typed, and the box shows the design again.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Iterable
from typing import Any

import viser

from .. import compat
from ..kinematics import DesignError, parameter_words
from .inbound import input_error

#: The hidden text input's label (the script finds the input by it).
CHANNEL_LABEL = "number typed"
#: Longest text that is read at all.
MAX_TYPED = 60
#: A number as typed: decimal point, optional exponent (no comma, no spaces, no "inf").
NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?")


def parse_payload(payload: Any) -> tuple[str, str] | None:
    """(uuid, text) of what the script wrote into the channel; None if it is not that."""
    try:
        data = json.loads(payload) if isinstance(payload, str) and payload else None
    except ValueError:
        return None
    if not isinstance(data, dict):
        return None
    uuid, text = data.get("uuid"), data.get("text")
    if not isinstance(uuid, str) or not isinstance(text, str):
        return None
    return uuid, text[:MAX_TYPED]


def typed_number(words: str, text: str) -> float:
    """The number `text` is, read strictly.

    Raises:
        DesignError: `invalid-parameter`, whose sentence names the box (`words`) and what
            was typed.
    """
    stripped = text.strip()
    if not stripped:
        raise DesignError("invalid-parameter", f"The {words} box was left empty: it takes a "
                          "number, such as 1.5.")
    if NUMBER.fullmatch(stripped):
        value = float(stripped)
        if math.isfinite(value):
            return value
    if re.fullmatch(r"[+-]?\d*,\d+", stripped):
        raise DesignError("invalid-parameter", f"{text!r} is not a number here: write "
                          f"decimals with a point, as in {stripped.replace(',', '.')}.")
    raise DesignError("invalid-parameter", f"{text!r} is not a number: the {words} box takes "
                      "a number, such as 1.5.")


def handle_typed(payload: Any, boxes: dict[str, viser.GuiInputHandle],
                 words_of: Callable[[viser.GuiInputHandle], str],
                 propose: Callable[[viser.GuiInputHandle, float], None],
                 refuse: Callable[[viser.GuiInputHandle, str, DesignError], None]) -> None:
    """Read one channel value and propose its number, or refuse it by name.

    Args:
        boxes: the number widgets by uuid (sliders and number inputs).
        words_of: a widget's name in words ("crank radius").
        propose: apply a number as if the box had sent it.
        refuse: refuse the text typed into a box (banner, toast, the box snaps back).
    """
    parsed = parse_payload(payload)
    if parsed is None or parsed[0] not in boxes:
        return
    handle = boxes[parsed[0]]
    try:
        value = typed_number(words_of(handle), parsed[1])
    except DesignError as err:
        refuse(handle, parsed[1], err)
        return
    propose(handle, value)


def wire_typed(gui: Any, widgets: Iterable[viser.GuiInputHandle],
               propose_design: Callable[..., Any], refused: Callable[..., None]) -> None:
    """Read the viewer's channel (`gui.typed`) for every number widget among `widgets`.

    Args:
        gui: the viewer's `GuiHandles`.
        widgets: its input widgets (`app.viewer.gui.input_handles`).
        propose_design: `Viewer.propose(name, value, client)`.
        refused: `Viewer._refused(client, handle, value, err)` (banner or toast, snap back).
    """
    names = {compat.handle_uuid(h): n for n, h in gui.params.items()}
    boxes = {compat.handle_uuid(h): h for h in widgets
             if isinstance(h, (viser.GuiSliderHandle, viser.GuiNumberHandle))}

    def words_of(handle: viser.GuiInputHandle) -> str:
        name = names.get(compat.handle_uuid(handle))
        return parameter_words(name) if name else handle.label

    def on_typed(event: Any) -> None:
        client = event.client

        def propose(handle: viser.GuiInputHandle, value: float) -> None:
            name = names.get(compat.handle_uuid(handle))
            if name is not None:
                propose_design(name, value, client)
                return
            err = input_error(handle, value)
            if err is not None:
                refused(client, handle, value, err)
            else:
                handle.value = value

        handle_typed(event.target.value, boxes, words_of, propose,
                     lambda handle, text, err: refused(client, handle, text, err))

    gui.typed.on_update(on_typed)
