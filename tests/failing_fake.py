"""Stand-in for the core's failing-design mode until it lands (INTERFACES.md item 1).

`solve(design, samples, method, require=False)` returns, for a design that turns through a
full cycle but fails a requirement (no-flapping, stroke-exceeded, output-rotates), the cycle
of how it really moves with `cycle.failures`; the speed engineer's branch builds it in the
core. Until then the tests install this fake wherever the real `solve` has no `require`
(`install_if_missing`); once the core has it, the fake is never used.
"""

from __future__ import annotations

import inspect
import re

from app.kinematics import DesignError
from app.kinematics import solve as real_solve
from app.kinematics.cycle import build_cycle
from app.kinematics.design import batch_of
from app.kinematics.solver import crank_angles, evaluate

MOVABLE = ("no-flapping", "stroke-exceeded", "output-rotates")


def core_has_failing_mode() -> bool:
    return "require" in inspect.signature(real_solve).parameters


def fake_solve(design, samples=360, method="closed-form", require=True):
    """The interface of INTERFACES.md item 1, on today's core."""
    try:
        cycle = real_solve(design, samples, method=method)
    except DesignError as err:
        err.crank_deg = getattr(err, "crank_deg", None)
        err.joint = _joint(err)
        if require or err.reason not in MOVABLE:
            raise
        ev = evaluate(batch_of(design), crank_angles(samples))
        cycle = build_cycle(design, ev.state, ev.tips, ev.figures, method)
        object.__setattr__(cycle, "failures", (err,))
        return cycle
    object.__setattr__(cycle, "failures", ())
    return cycle


def _joint(err: DesignError) -> str | None:
    found = re.search(r"Joint (c[123])", err.message)
    return found.group(1) if err.reason == "stroke-exceeded" and found else None


def install_if_missing(monkeypatch) -> None:
    """Give the modules that solve snapshots the failing-design mode (if the core lacks it)."""
    if core_has_failing_mode():
        return
    import app.state

    monkeypatch.setattr(app.state, "solve", fake_solve)
