"""ggopt.core.objectives: the objective registry (docs/guide/objectives.md).

Every objective an optimizer, a sweep or a study can ask for is defined here once.
"""

from .registry import (ALTITUDE, BUDGET, ECCENTRICITY, OBJECTIVES, STABILITY_MARGIN, Objective, Parameter, compute,
                       default_objectives, format_value, get_objective, objectives_for)

__all__ = ["Objective", "Parameter", "OBJECTIVES", "STABILITY_MARGIN", "get_objective", "objectives_for",
           "default_objectives", "compute", "ECCENTRICITY", "ALTITUDE", "BUDGET", "format_value"]
