"""Assign viser properties only when they change, and send arrays without viser's casts.

viser skips sending an unchanged value, but only after casting it against the property's type
hints, which costs more than comparing first; an update of the whole viewer makes dozens of
assignments, many of which change nothing. So values are compared first. Arrays that did
change are cast here to the precision the handle stores and queued directly
(`compat.queue_prop_update`, the one step of viser's setter that sends; viser 1.1 has no
public way to skip the cast), which is what the setter would store and send, for less work.
The costs measured are in docs/benchmarks.md.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import compat

#: Chart data goes out as float32: 7 significant digits, more than a chart or its legend
#: shows, at half the bytes of viser's float64.
SERIES_DTYPE = np.float32


def assign(handle: Any, **props: Any) -> None:
    """Set each property of `handle` whose current value differs (scalars, text, flags)."""
    for name, value in props.items():
        if getattr(handle, name) != value:
            setattr(handle, name, value)


def same_array(stored: np.ndarray, value: np.ndarray) -> bool:
    """Whether a stored array already holds `value` at its stored precision."""
    return stored.shape == value.shape and np.array_equal(stored, value.astype(stored.dtype))


def assign_array(handle: Any, name: str, value: np.ndarray) -> bool:
    """Set array property `name` unless it already holds `value` at its stored precision.

    Returns:
        True if the value changed (and was sent).
    """
    stored = getattr(handle, name)
    cast = np.asarray(value, dtype=stored.dtype)
    if stored.shape == cast.shape and np.array_equal(stored, cast):
        return False
    if compat.stores_prop(handle, name):    # a plain property: store it, send a copy
        setattr(compat.handle_props(handle), name, cast.copy())
        compat.queue_prop_update(handle, name, cast.copy())
    else:                                   # a pose (position, wxyz): viser's own setter
        setattr(handle, name, cast)
    return True


def assign_series(handle: Any, name: str, value: tuple[np.ndarray, ...]) -> bool:
    """Set a tuple-of-arrays property (uPlot data) unless every array is unchanged; sent as
    `SERIES_DTYPE`.

    Returns:
        True if the value changed (and was sent).
    """
    stored = getattr(handle, name)
    cast = tuple(np.asarray(a, dtype=SERIES_DTYPE) for a in value)
    if len(stored) == len(cast) and all(
            a.shape == b.shape and np.array_equal(a, b) for a, b in zip(stored, cast)):
        return False
    setattr(compat.handle_props(handle), name, cast)
    compat.queue_prop_update(handle, name, tuple(a.copy() for a in cast))
    return True
