"""The kinematics core: pure numpy, no viser, fastapi or trimesh.

    >>> from app.kinematics import PRESETS, solve
    >>> round(solve(PRESETS["paper-prototype"]).summary.flap_pp_deg, 3)
    17.945
"""

from .cycle import ARRAY_FIELDS, BODIES, Cycle
from .design import (
                     GROUPS,
                     READINGS,
                     Design,
                     Range,
                     parameter_choices,
                     parameter_doc,
                     parameter_group,
                     parameter_label,
                     parameter_names,
                     parameter_range,
                     parameter_words,
)
from .errors import REASONS, DesignError, Warning
from .geometry import JointAxis, joint_axes
from .mechanisms import MECHANISMS
from .presets import DESCRIPTIONS, PRESETS
from .solver import MAX_SAMPLES, METHODS, MIN_SAMPLES, solve
from .summary import TRAIL_SHAPES, Summary

__all__ = [
    "ARRAY_FIELDS", "BODIES", "Cycle", "GROUPS", "READINGS", "Design", "Range",
    "parameter_choices", "parameter_doc", "parameter_group", "parameter_label",
    "parameter_names", "parameter_range", "parameter_words", "REASONS", "DesignError",
    "Warning", "JointAxis", "joint_axes", "MECHANISMS", "DESCRIPTIONS", "PRESETS", "MAX_SAMPLES",
    "METHODS", "MIN_SAMPLES", "solve", "TRAIL_SHAPES", "Summary",
]
