"""The sweep map's read-outs as its inline handler builds them (for headless tests)."""

from __future__ import annotations

import base64

import numpy as np


def shown_values(values: dict) -> list[str]:
    """Every cell's read-out of one quantity as the map's handler builds it (a port of its
    few lines: base64 int16/int32 digits, the point put back, negative zeros)."""
    if "s" in values:
        return values["s"].split(";")
    d, zeros = values["d"], set(values["z"])
    out = []
    ints = np.frombuffer(base64.b64decode(values["b"]), "<i2" if values["w"] == 2 else "<i4")
    for i, k in enumerate(ints.tolist()):
        t = str(abs(k)).rjust(d + 1, "0")
        out.append(("-" if k < 0 or i in zeros else "") + (f"{t[:-d]}.{t[-d:]}" if d else t))
    return out
