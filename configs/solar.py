"""The ``[physical]`` table of a spacecraft description (docs/solar.md section 5).

The parser is :mod:`ggopt.core.environment.physical` (pure, no file I/O; the registry's solar objectives
use it on an Evaluation's spacecraft); re-exported here beside the other description readers.
"""

from ggopt.core.environment.physical import parse_physical, physical_of

__all__ = ["parse_physical", "physical_of"]
