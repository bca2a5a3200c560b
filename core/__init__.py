"""ggopt.core: the pure numeric core (no I/O, no printing, no CLI).

The Etkin model (docs/model.md), the batched modal evaluator, the forced pitch
response and the objective registry.
"""

from .errors import ConfigError, DesignError, GGoptError, GroupError, ObjectiveError
from .analysis.evaluate import Evaluation, Mode, evaluate
from .analysis.forced import ForcedResponse, forced_response
from .analysis.modal import GroupModes, solve_modes, t_half_orbits, period_orbits
from .spacecraft.model import inertias, lateral_system, longitudinal_system, paper_systems
from .objectives import OBJECTIVES, Objective, compute, default_objectives, get_objective, objectives_for
from .spacecraft.params import GROUPS, check_group
from .spacecraft.system import Block, SecondOrderSystem

__all__ = [
    "ConfigError", "DesignError", "GGoptError", "GroupError", "ObjectiveError",
    "Evaluation", "Mode", "evaluate", "ForcedResponse", "forced_response",
    "GroupModes", "solve_modes", "t_half_orbits", "period_orbits",
    "inertias", "lateral_system", "longitudinal_system", "paper_systems",
    "OBJECTIVES", "Objective", "compute", "default_objectives", "get_objective", "objectives_for",
    "GROUPS", "check_group",
    "Block", "SecondOrderSystem",
]
