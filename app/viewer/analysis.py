"""Words for the analysis panels: a synthesis proposal and the Jacobian at one crank angle.

Pure functions of the core's `Proposal` and `JacobianReport` (or the `DesignError` it
raised), so tests compare what is shown with `synthesize` and `jacobian_at`.
"""

from __future__ import annotations

import math

from ..kinematics import DesignError
from ..kinematics.analysis import JacobianReport, Proposal
from ..kinematics.design import parameter_range

JOINTS = ("crank", "c1", "c2", "c3")
ROWS = ("vx (mm/rad)", "vy (mm/rad)", "vz (mm/rad)", "ωx", "ωy", "ωz")
SYNTHESIS_HELP = ("Pick a target peak-to-peak flapping angle and the length to change, then "
                  "**Propose**: the value comes from the closed form (the exact amplitude law "
                  "where it holds). **Apply** makes it the shared design.")


def proposal_markdown(result: Proposal | DesignError, current_value: float,
                      name: str | None = None) -> str:
    """A proposal (the value, what `solve` gives with it, how it was found) or why not.

    `name`: the changed parameter in words (default: its field name).
    """
    if isinstance(result, DesignError):
        return f"**Cannot ({result.reason})**: {result.message}"
    unit = parameter_range(result.parameter).unit
    how = "the exact amplitude law" if result.method == "exact" else "bisection on the closed form"
    return (f"Proposed **{name or result.parameter} = {result.value:.4f} {unit}** (now "
            f"{current_value:.4f} {unit}): peak-to-peak **{result.flap_pp_deg:.3f}°** "
            f"from {how}. **Apply** to use it.")


def jacobian_markdown(report: JacobianReport | DesignError, crank_deg: float | None = None
                      ) -> str:
    """The crank angle it is at, the velocity ratio, the 6 x 4 Jacobian as a table,
    manipulability and slide conditioning; or why there is none at `crank_deg`."""
    if isinstance(report, DesignError):
        at = f" at crank angle {crank_deg:.0f}°" if crank_deg is not None else ""
        return f"**No Jacobian{at} ({report.reason})**: {report.message}"
    header = "| | " + " | ".join(JOINTS) + " |\n|---|" + "---:|" * len(JOINTS)
    rows = ["| " + name + " | " + " | ".join(_entry(v) for v in row) + " |"
            for name, row in zip(ROWS, report.jacobian)]
    return "\n\n".join([
        f"**Jacobian at crank angle {report.crank_deg:.0f}°** (the angle shown when the "
        "animation was last paused or scrubbed)",
        f"Velocity ratio d(flap)/d(crank) **{report.velocity_ratio:+.4f}**",
        "\n".join([header, *rows]),
        f"Manipulability √det(JᵀJ) **{report.manipulability:.4g}**",
        f"Slide matrix [u1, −v, −u3]: condition number **{_number(report.slide_condition)}**, "
        f"determinant **{report.slide_det:+.4f}**; {jam_note(report)}",
    ])


def jam_note(report: JacobianReport) -> str:
    """How far from a jam: |det| of the three unit slide axes is the volume they span."""
    return (f"|det| {abs(report.slide_det):.3f} of 1: 1 when the slide axes are perpendicular, "
            "0 when they fall into one plane and the mechanism jams")


def _entry(v: float) -> str:
    text = f"{v:.3f}"
    return "0.000" if text == "-0.000" else text


def _number(x: float) -> str:
    return "∞" if math.isinf(x) else f"{x:.4g}"
