"""Will it fly? Mass properties, quasi-steady lift and inverse dynamics (docs/model.md, "Forces").

Numpy on top of the kinematics: every figure is read from the solved `Cycle`.

    >>> from app.kinematics import PRESETS
    >>> from app.forces import solve_forces
    >>> f = solve_forces(PRESETS["paper-prototype"])
    >>> round(f.summary.lift_to_weight, 3)
    0.031
"""

from .dynamics import JOINTS, Reaction
from .mass import BodyMass, mass_properties
from .solver import ForceCycle, forces_of, solve_forces
from .summary import ForceSummary

__all__ = ["JOINTS", "Reaction", "BodyMass", "mass_properties", "ForceCycle", "forces_of",
           "solve_forces", "ForceSummary"]
