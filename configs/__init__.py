"""Presets, start points and studies shipped with ggopt, and the TOML loader.

The TOML files live beside this module and are installed with the package,
so ``--start A`` works from any directory. A design is resolved in layers,
later ones winning: the preset, then the start point, then ``--set`` pairs.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Iterable, Mapping

from ggopt.core.errors import ConfigError, DesignError
from ggopt.core.spacecraft.params import KEYS, PARAMS, as_batch, check_group, check_keys, suggest, validate

__all__ = [
    "Preset",
    "Start",
    "ResolvedDesign",
    "DEFAULT_PRESETS",
    "read_toml",
    "preset_names",
    "start_names",
    "load_preset",
    "load_start",
    "parse_set",
    "parse_finite",
    "check_unique_sets",
    "resolve_design",
    "config_path",
    "si_conversions",
]

#: Each group's preset when none is given.
DEFAULT_PRESETS = {
    "longitudinal": "etkin-longitudinal",
    "lateral": "etkin-lateral",
    "three-axis": "three-axis",
}


@dataclass(frozen=True)
class Preset:
    """A complete spacecraft: every design key, plus its default group."""

    name: str
    description: str
    group: str
    design: dict[str, float]


@dataclass(frozen=True)
class Start:
    """A partial design laid over a preset.

    ``si`` and ``units`` hold a ``[units]`` table's SI values and its body
    mass, length and orbit, converted when the preset is known
    (:func:`resolve_design`, docs/conventions.md "Units").
    """

    name: str
    description: str
    reconstructed: bool
    design: dict[str, float]
    si: dict[str, float] = field(default_factory=dict)
    units: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class ResolvedDesign:
    """A validated design and where it came from."""

    group: str
    preset: str
    start: str | None
    design: dict[str, float]
    start_reconstructed: bool = False
    overrides: dict[str, float] = field(default_factory=dict)
    #: One line per SI value converted from the start's [units] table (printed by the CLI).
    conversions: list[str] = field(default_factory=list)
    #: A spacecraft description (docs/spacecraft.md) when the preset is not one of the paper's.
    spacecraft: object = None

    @property
    def start_label(self) -> str | None:
        """The start point's name, marked "(reconstructed)" where it is (point A)."""
        if self.start is None:
            return None
        return f"{self.start} (reconstructed)" if self.start_reconstructed else self.start


def config_path(*parts: str) -> Path:
    """Path of a file shipped in ``ggopt/configs``.

    Parameters
    ----------
    *parts : str
        Path components below ``ggopt/configs``, e.g. ``("starts", "A.toml")``.
    """
    return Path(str(resources.files("ggopt.configs").joinpath(*parts)))


def read_toml(path: str | Path) -> dict:
    """Parse a TOML file; a syntax error becomes a ConfigError with its line.

    Parameters
    ----------
    path : str or Path
        The file to read.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"file not found: {path}") from None
    except IsADirectoryError:
        raise ConfigError(f"{path} is a directory; valid: a TOML file") from None
    except OSError as exc:
        raise ConfigError(f"cannot read {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"cannot read {path}: not UTF-8 text; valid: a TOML file") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: TOML error: {exc}") from None


def _names(folder: str) -> list[str]:
    return sorted(p.name[:-5] for p in resources.files("ggopt.configs").joinpath(folder).iterdir()
                  if p.name.endswith(".toml"))


def _shipped(name: str, names: list[str]) -> str | None:
    """The shipped name ``name`` stands for, matched case-insensitively (``a`` is ``A``)."""
    if name in names:
        return name
    near = [n for n in names if n.lower() == name.lower()]
    return near[0] if len(near) == 1 else None


def preset_names() -> list[str]:
    """Names of the shipped presets."""
    return _names("presets")


def start_names() -> list[str]:
    """Names of the shipped start points."""
    return _names("starts")


def _design_table(data: dict, source: str) -> dict[str, float]:
    table = data.get("design", {})
    if not isinstance(table, dict):
        raise ConfigError(f"{source}: [design] must be a table of key = number")
    out = {}
    for key, value in table.items():
        if key not in PARAMS:
            raise DesignError(f"{source}: unknown design key '{key}'{suggest(key, KEYS)}; valid: {', '.join(KEYS)}")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise DesignError(f"{source}: {key} = {value!r} is not a number; valid: {PARAMS[key].range_text}")
        if not math.isfinite(value):
            raise DesignError(f"{source}: {key} = '{float(value)!r}' is not a finite number; "
                              f"valid: {PARAMS[key].range_text}")
        out[key] = float(value) + 0.0
    return out


def _check_top(data: dict, allowed: Iterable[str], source: str) -> None:
    for key in data:
        if key not in allowed:
            raise ConfigError(f"{source}: unknown key '{key}'{suggest(key, allowed)}; valid: {', '.join(allowed)}")


def load_preset(name: str) -> Preset:
    """Load a shipped preset by name (case-insensitive).

    Parameters
    ----------
    name : str
        ``etkin-longitudinal``, ``etkin-lateral`` or ``three-axis``.
    """
    names = preset_names()
    if _shipped(name, names) is None:
        raise ConfigError(f"unknown preset '{name}'{suggest(name, names)}; valid: {', '.join(names)}")
    name = _shipped(name, names)
    source = f"preset {name}"
    from .spacecraft import spacecraft_from_dict  # the presets are spacecraft descriptions (docs/spacecraft.md)

    sc = spacecraft_from_dict(read_toml(config_path("presets", f"{name}.toml")), source, name)
    design = sc.defaults
    missing = [k for k in KEYS if k not in design]
    if missing or len(design) != len(KEYS):
        raise ConfigError(f"{source}: [parameters] must be the design keys {', '.join(KEYS)}")
    return Preset(name, sc.description, check_group(sc.group), design)


def load_start(name_or_path: str) -> Start:
    """Load a start point: a shipped name (``A``) or a path to a TOML file.

    The file holds an optional ``description`` and a ``[design]`` table of
    any subset of the design keys.

    Parameters
    ----------
    name_or_path : str
        A shipped start point (``A``, ``paper-optimum``, ``fig5``) or a TOML file.
    """
    path = Path(name_or_path)
    names = start_names()
    valid = f"valid: {', '.join(names)}, or a FILE.toml"
    if not str(name_or_path).strip():
        raise ConfigError(f"--start is empty ('{name_or_path}'); {valid}")
    if path.is_dir():
        raise ConfigError(f"--start {name_or_path} is a directory; {valid}")
    if path.is_file():
        name = str(path)  # an existing file wins over a shipped name
    elif _shipped(name_or_path, names):
        name = _shipped(name_or_path, names)
        path = config_path("starts", f"{name}.toml")
    elif path.suffix == ".toml":
        raise ConfigError(f"--start {name_or_path}: file not found; {valid}")
    else:
        raise ConfigError(f"unknown start point '{name_or_path}'{suggest(name_or_path, names)}; {valid}")
    source = f"start {name}"
    data = read_toml(path)
    _check_top(data, ("description", "reconstructed", "design", "units"), source)
    units, si = _units_table(data, source)
    if not data.get("design") and not si:  # an empty file is a mistake, not "the preset unchanged"
        raise ConfigError(f"{source}: no [design] keys (the file sets nothing); valid: a [design] table "
                          f"of one or more of {', '.join(KEYS)}, or SI values in [units]")
    design = _design_table(data, source)
    from ggopt.core.environment.units import SI_KEYS

    for k in si:
        if SI_KEYS[k][0] in design:
            raise ConfigError(f"{source}: {SI_KEYS[k][0]} is given twice, in [design] and as [units] {k}; "
                              "valid: one of them")
    return Start(name, str(data.get("description", "")), bool(data.get("reconstructed", False)), design, si, units)


#: The [units] table's own keys (the rest are SI design values, :data:`ggopt.core.environment.units.SI_KEYS`).
UNITS_KEYS = ("body_mass_kg", "a_m", "altitude_km", "orbit_period_min")


def _units_table(data: dict, source: str) -> tuple[dict, dict]:
    """({body_mass_kg, a_m, altitude_km | orbit_period_min}, {SI key: value}) of a start file's [units]."""
    from ggopt.core.environment.units import SI_KEYS

    table = data.get("units", {})
    if not isinstance(table, dict):
        raise ConfigError(f"{source}: [units] must be a table of key = number")
    if not table:
        return {}, {}
    allowed = UNITS_KEYS + tuple(SI_KEYS)
    for key, value in table.items():
        if key not in allowed:
            raise ConfigError(f"{source}: [units] unknown key '{key}'{suggest(key, allowed)}; valid: {', '.join(allowed)}")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"{source}: [units] {key} = {value!r} is not a finite number")
    for key in ("body_mass_kg", "a_m"):
        if key not in table:
            raise ConfigError(f"{source}: [units] needs {key} (the body's mass in kg and a in m) to convert SI values")
        if table[key] <= 0:
            raise ConfigError(f"{source}: [units] {key} = {table[key]!r} is out of range; valid: > 0")
    if "altitude_km" in table and "orbit_period_min" in table:
        raise ConfigError(f"{source}: [units] altitude_km and orbit_period_min are both given; valid: one of them")
    units = {k: float(table[k]) for k in UNITS_KEYS if k in table}
    return units, {k: float(v) for k, v in table.items() if k in SI_KEYS}


def si_conversions(start: Start, base: dict[str, float]) -> tuple[dict[str, float], list[str]]:
    """The nondimensional keys of a start's SI values (docs/model.md section 4), and one line per conversion.

    Parameters
    ----------
    start : Start
        With ``si`` and ``units`` from its ``[units]`` table.
    base : dict
        The design it is laid over (the preset with the start's [design]),
        for A_b0 and B_b0 in the damping and coupler normalizations.
    """
    from ggopt.core.environment.units import SI_KEYS, orbit_from_altitude, orbit_from_period, si_to_design

    if not start.si:
        return {}, []
    u = start.units
    orbit = (orbit_from_altitude(u["altitude_km"]) if "altitude_km" in u else
             orbit_from_period(u["orbit_period_min"]) if "orbit_period_min" in u else None)
    design = si_to_design(start.si, u["body_mass_kg"], u["a_m"], base, orbit)
    lines = [f"units: m_b = {u['body_mass_kg']:g} kg, a = {u['a_m']:g} m"
             + (f", orbit period {orbit.period_s / 60:.4g} min (omega_0 {orbit.rate:.4g} rad/s)" if orbit else "")]
    for k, v in start.si.items():
        key, what = SI_KEYS[k]
        lines.append(f"units: {k} = {v:g} ({what}) -> {key} = {design[key]:.6g}")
    return design, lines


def check_unique_sets(items: Iterable, where: str = "--set") -> None:
    """Refuse a design key set twice in one list of overrides (a mistake, not an override).

    Parameters
    ----------
    items : iterable of "KEY=VALUE" or (key, value)
    where : str
        Where the list comes from, for the message (``--set``, ``study fig10.toml: set``).

    Raises
    ------
    DesignError
        ``--set b_a is given twice (b_a=3 and b_a=4); valid: each key at most once``.
    """
    seen: dict[str, str] = {}
    for item in items:
        text = item.strip() if isinstance(item, str) else f"{item[0]}={item[1]!r}"
        key = text.partition("=")[0].strip()
        if key in PARAMS and key in seen:
            raise DesignError(f"{where} {key} is given twice ({seen[key]} and {text}); valid: each key at most once")
        seen.setdefault(key, text)


def parse_finite(text: str, label: str, error: type[Exception] = ConfigError, valid: str | None = None) -> float:
    """Parse a finite number typed by a user, or raise ``error`` naming it.

    The one wording of a bad number everywhere (the command line's ``ggopt.cli.options.check_number``
    says the same): ``<label> '<text>' is not a number`` or ``<label> '<text>' is not a finite
    number``, then ``; valid: <valid>`` when given.

    Parameters
    ----------
    text : str
        The number as typed.
    label : str
        What it is, the start of the message (``"--bounds 'b_a=1:x':"``).
    error : type of Exception
        The exception raised.
    valid : str, optional
        The valid range, for the message's ``valid:`` part.
    """
    tail = f"; valid: {valid}" if valid else ""
    try:
        x = float(text)
    except (ValueError, TypeError):
        raise error(f"{label} '{text}' is not a number{tail}") from None
    if not math.isfinite(x):
        raise error(f"{label} '{text}' is not a finite number{tail}")
    return x


def parse_set(text: str) -> tuple[str, float]:
    """Parse one ``KEY=VALUE`` override into (key, float).

    Parameters
    ----------
    text : str
        The override as typed, e.g. ``"b_a=3.2"``.
    """
    key, sep, value = text.partition("=")
    key, value = key.strip(), value.strip()
    if not sep or not key or not value:
        raise DesignError(f"malformed --set '{text}': expected KEY=VALUE, e.g. b_a=3.0")
    check_keys([key])
    number = parse_finite(value, f"{key} =", DesignError, PARAMS[key].range_text)
    return key, number + 0.0  # -0.0 is 0.0


def _typed_set(item) -> tuple[str, float]:
    """A typed override (key, number), checked like :func:`parse_set` checks text."""
    key, value = item
    check_keys([key])
    if isinstance(value, (bool, str)) or not isinstance(value, (int, float)) and not hasattr(value, "__float__"):
        raise DesignError(f"{key} = {value!r} is not a number; valid: {PARAMS[key].range_text}")
    number = float(value)
    if not math.isfinite(number):
        raise DesignError(f"{key} = '{number!r}' is not a finite number; valid: {PARAMS[key].range_text}")
    return key, number + 0.0  # -0.0 is 0.0


def resolve_design(
    group: str,
    preset: str | None = None,
    start: str | None = None,
    sets: Mapping[str, float] | Iterable[str | tuple[str, float]] = (),
    *,
    descriptions: bool = False,
) -> ResolvedDesign:
    """Lay a start point and overrides over a preset, and validate the result.

    Parameters
    ----------
    group : str
        One of :data:`ggopt.core.spacecraft.params.GROUPS`.
    preset : str, optional
        Defaults to the group's (:data:`DEFAULT_PRESETS`).
    start : str, optional
        A start point name or FILE.toml.
    sets : mapping key -> float, or iterable of (key, value) or ``"KEY=VALUE"``
        Overrides, applied last, in order (a later one for the same key wins;
        callers that take a list from one person check it with
        :func:`check_unique_sets`).
    descriptions : bool
        Accept any spacecraft description (a shipped name or FILE.toml,
        docs/spacecraft.md) as ``preset``; the result then carries it in
        ``spacecraft`` and its design holds the description's own keys. Callers
        that handle only the paper's keys leave it False and get a one-line
        error for such a preset.
    """
    check_group(group)
    if preset is not None and _shipped(preset, preset_names()) is None:
        from .spacecraft import find_description, resolve_spacecraft_design  # a description file or shipped one

        if not descriptions:
            find_description(preset)  # an unknown name or a missing file says so first
            raise ConfigError(
                f"--preset {preset}: spacecraft descriptions with their own design keys are not supported by "
                f"this command yet (they are by modes, forced, linearize, sweep, optimize and batch studies of those kinds); valid: {', '.join(preset_names())}")
        return resolve_spacecraft_design(group, preset, start, sets)
    p = load_preset(preset or DEFAULT_PRESETS[group])
    design = dict(p.design)
    s = load_start(start) if start is not None else None
    conversions: list[str] = []
    if s:
        design.update(s.design)
        si, conversions = si_conversions(s, design)
        design.update(si)
    overrides = {}
    for item in (sets.items() if isinstance(sets, Mapping) else sets):
        key, value = parse_set(item) if isinstance(item, str) else _typed_set(item)
        overrides[key] = value
    design.update(overrides)
    params, _ = as_batch(design)
    validate(params)
    return ResolvedDesign(group, p.name, s.name if s else None, design,
                          bool(s and s.reconstructed), overrides, conversions)
