"""The groups of equations, and the one-line suggestions of the error messages.

A design's keys, meanings, units and ranges belong to its spacecraft
description (:class:`ggopt.core.spacecraft.description.Parameter`, the ``[parameters]``
of a description file; the paper's in configs/presets/*.toml, docs/model.md
section 4); which keys enter a group's equations is computed from the
generated equations (:meth:`ggopt.core.spacecraft.linear.LinearModel.keys_in`).
"""

from __future__ import annotations

import difflib

from ..errors import GroupError

__all__ = ["GROUPS", "check_group", "suggest"]

#: The groups of equations ggopt evaluates.
GROUPS: tuple[str, ...] = ("longitudinal", "lateral", "three-axis")


def suggest(word: str, choices) -> str:
    """A ``" (did you mean 'x'?)"`` suffix naming the nearest choice, or ``""``."""
    near = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.5)
    return f" (did you mean '{near[0]}'?)" if near else ""


def check_group(group: str) -> str:
    """Return ``group`` if it is one of :data:`GROUPS`, else raise GroupError."""
    if group not in GROUPS:
        raise GroupError(
            f"unknown group '{group}'{suggest(group, GROUPS)}; valid: {', '.join(GROUPS)}"
        )
    return group
