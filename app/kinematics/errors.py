"""Typed rejections and warnings of the kinematics core."""

from __future__ import annotations

from dataclasses import dataclass

#: Every reason a design can be rejected for (docs/model.md section 6).
REASONS = (
    "invalid-parameter",
    "not-assemblable",
    "output-rotates",
    "no-flapping",
    "jams",
    "stroke-exceeded",
)


class DesignError(ValueError):
    """A design the mechanism cannot realise.

    Attributes:
        reason: one of `REASONS`, stable and machine-readable.
        message: one sentence a student understands.
        parameter: the offending `Design` field, when one is to blame.
        crank_deg: for a design that cannot turn, the crank angle (deg, 0..360) where the turn
            fails; None where it fails everywhere or the question does not apply.
        joint: for a stroke-exceeded failure, the joint that overruns ("c1", "c2" or "c3").
    """

    def __init__(self, reason: str, message: str, parameter: str | None = None, *,
                 crank_deg: float | None = None, joint: str | None = None):
        if reason not in REASONS:
            raise ValueError(f"unknown rejection reason {reason!r}")
        super().__init__(f"{reason}: {message}")
        self.reason = reason
        self.message = message
        self.parameter = parameter
        self.crank_deg = crank_deg
        self.joint = joint

    def as_dict(self) -> dict[str, str | None]:
        return {"reason": self.reason, "message": self.message, "parameter": self.parameter}


@dataclass(frozen=True)
class Warning:
    """Something the user should know about an accepted design."""

    code: str
    message: str

    def as_dict(self) -> dict[str, str]:
        return {"code": self.code, "message": self.message}
