"""Assign viser properties only when they change.

viser skips sending an unchanged value, but only after casting it against the property's type
hints (about 20 us per assignment, 40 us for a face array); an update of the whole viewer makes
dozens of such assignments that change nothing. Comparing first costs a microsecond or two.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def assign(handle: Any, **props: Any) -> None:
    """Set each property of `handle` whose current value differs (scalars, text, flags)."""
    for name, value in props.items():
        if getattr(handle, name) != value:
            setattr(handle, name, value)


def same_array(stored: np.ndarray, value: np.ndarray) -> bool:
    """Whether a stored array already holds `value` at its stored precision."""
    return stored.shape == value.shape and np.array_equal(stored, value.astype(stored.dtype))


def assign_array(handle: Any, name: str, value: np.ndarray) -> None:
    """Set array property `name` unless it already holds `value` at its stored precision."""
    if not same_array(getattr(handle, name), value):
        setattr(handle, name, value)


def assign_series(handle: Any, name: str, value: tuple[np.ndarray, ...]) -> None:
    """Set a tuple-of-arrays property (uPlot data) unless every array is unchanged."""
    stored = getattr(handle, name)
    if len(stored) != len(value) or not all(
            a.shape == b.shape and np.array_equal(a, b) for a, b in zip(stored, value)):
        setattr(handle, name, value)
