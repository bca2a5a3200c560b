"""Exceptions raised by the ggopt library.

Every library error subclasses a builtin so that callers who do not know
ggopt can still catch it (``except ValueError``). The command-line layer maps
:class:`GGoptError` subclasses to a one-line message and exit code 2.
"""

from __future__ import annotations


class GGoptError(Exception):
    """Base class of every error ggopt raises on purpose."""


class DesignError(GGoptError, ValueError):
    """A design parameter is unknown, malformed or out of its valid range."""


class ConfigError(GGoptError, ValueError):
    """A preset, start point, study or TOML file is missing or invalid."""


class ObjectiveError(GGoptError, ValueError):
    """An objective is unknown or does not apply to the group."""


class GroupError(GGoptError, ValueError):
    """An unknown group of equations was asked for."""
