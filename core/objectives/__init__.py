"""ggopt.core.objectives: the objective registry (docs/guide/objectives.md).

Every objective an optimizer, a sweep or a study can ask for is defined here once, registered
by :func:`register` in its topic module: :mod:`.eigen` (the circular orbit's eigenvalues and
forced response), :mod:`.elliptic` (Floquet, the exact elliptic orbit), :mod:`.solar` (solar
radiation; needs a ``[physical]`` table).
"""

from .registry import (OBJECTIVES, STABILITY_MARGIN, Objective, Parameter, compute, default_objectives, format_value,
                       get_objective, objectives_for, register)
from . import eigen, elliptic, solar  # noqa: E402,F401  (register, in registry order)
from .elliptic import ECCENTRICITY
from .solar import ALTITUDE, BUDGET

__all__ = ["Objective", "Parameter", "OBJECTIVES", "STABILITY_MARGIN", "register", "get_objective",
           "objectives_for", "default_objectives", "compute", "ECCENTRICITY", "ALTITUDE", "BUDGET", "format_value"]
