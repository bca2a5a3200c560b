"""Shell completion of ggopt's names: presets, starts, groups, objectives, design keys, methods.

click completes commands, options and choices; these callbacks add the
names ggopt ships. Enable it once per shell (docs/conventions.md, "Shell
completion")::

    eval "$(_GGOPT_COMPLETE=bash_source ggopt)"     # bash, in ~/.bashrc
    eval "$(_GGOPT_COMPLETE=zsh_source ggopt)"      # zsh, in ~/.zshrc
    _GGOPT_COMPLETE=fish_source ggopt | source       # fish
"""

from __future__ import annotations

from click.shell_completion import CompletionItem


def _match(names, incomplete: str):
    low = incomplete.lower()
    return [CompletionItem(n) for n in names if n.lower().startswith(low)]


def complete_preset(ctx, param, incomplete):
    """Shipped preset names."""
    from ggopt.configs import preset_names

    return _match(preset_names(), incomplete)


def complete_start(ctx, param, incomplete):
    """Shipped start points, then TOML files."""
    from ggopt.configs import start_names

    return _match(start_names(), incomplete) + [CompletionItem(incomplete, type="file")]


def complete_objective(ctx, param, incomplete):
    """Objective names of the registry (for --constraint: NAME<= / NAME>=)."""
    from ggopt.core import OBJECTIVES

    return _match(OBJECTIVES, incomplete)


def _design_keys(ctx) -> tuple[str, ...]:
    """The design keys of the command's --preset (default: the group's preset; the paper's keys)."""
    from ggopt.configs import spacecraft_of
    from ggopt.core.errors import GGoptError

    params = getattr(ctx, "params", None) or {}
    group = params.get("group") or "three-axis"
    try:
        return spacecraft_of(params.get("preset"), group).keys
    except (GGoptError, OSError):
        return spacecraft_of(None, "three-axis").keys


def complete_key_value(ctx, param, incomplete):
    """``KEY=``: the design keys, with their '=' (for --set, --grid, --bounds)."""
    if "=" in incomplete:
        return []
    return _match([k + "=" for k in _design_keys(ctx)], incomplete)


def complete_keys(ctx, param, incomplete):
    """A comma-separated list of design keys (--free): completes the last one."""
    keys = _design_keys(ctx)
    head, _, last = incomplete.rpartition(",")
    given = set(head.split(",")) if head else set()
    prefix = head + "," if head else ""
    return [CompletionItem(prefix + k) for k in keys if k.startswith(last) and k not in given]


def complete_method(ctx, param, incomplete):
    """Optimizer names (and nlopt:ALGORITHM)."""
    from ggopt.optimizers import method_names

    return _match(method_names(), incomplete)


def complete_study(ctx, param, incomplete):
    """Shipped studies (fig5 ... fig10), then TOML files."""
    from ggopt.configs import config_path

    names = sorted(p.stem for p in config_path("studies").glob("*.toml"))
    return _match(names, incomplete) + [CompletionItem(incomplete, type="file")]


def complete_batch(ctx, param, incomplete):
    """The shipped batch (ci), then TOML files."""
    return _match(["ci"], incomplete) + [CompletionItem(incomplete, type="file")]
