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
from ggopt.core.spacecraft.params import check_group, suggest

__all__ = [
    "older_names",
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
    "spacecraft_of",
    "default_start",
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
    #: The spacecraft description (docs/spacecraft.md) the design is of: the paper's presets are descriptions too.
    spacecraft: object = field(kw_only=True)

    @property
    def keys(self) -> tuple[str, ...]:
        """The design keys, the description's ``[parameters]`` in order."""
        return self.spacecraft.keys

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


def _design_table(data: dict, source: str, table: Mapping | None) -> dict[str, float]:
    """A start file's [design] table; keys checked against ``table`` (a description's parameters) when given."""
    design = data.get("design", {})
    if not isinstance(design, dict):
        raise ConfigError(f"{source}: [design] must be a table of key = number")
    out = {}
    for key, value in design.items():
        if table is not None:
            _known_key(key, table, f"{source}: ")
        rng = table[key].range_text if table is not None else "a finite number"
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise DesignError(f"{source}: {key} = {value!r} is not a number; valid: {rng}")
        if not math.isfinite(value):
            raise DesignError(f"{source}: {key} = '{float(value)!r}' is not a finite number; valid: {rng}")
        out[key] = float(value) + 0.0
    return out


def _known_key(key: str, table: Mapping, where: str = "", name: str | None = None) -> None:
    """Raise DesignError unless ``key`` is one of a description's design keys (``table``)."""
    if key not in table:
        keys = list(table)
        of = f" for {name}" if name else ""
        raise DesignError(f"{where}unknown design key '{key}'{suggest(key, keys)}{of}; "
                          f"valid: {', '.join(keys) or 'none (no [parameters] table)'}")


def _check_top(data: dict, allowed: Iterable[str], source: str) -> None:
    for key in data:
        if key not in allowed:
            raise ConfigError(f"{source}: unknown key '{key}'{suggest(key, allowed)}; valid: {', '.join(allowed)}")


def load_preset(name: str) -> Preset:
    """A shipped preset by name (case-insensitive): its spacecraft description's defaults and group.

    Parameters
    ----------
    name : str
        ``etkin-longitudinal``, ``etkin-lateral`` or ``three-axis``.
    """
    names = preset_names()
    if _shipped(name, names) is None:
        raise ConfigError(f"unknown preset '{name}'{suggest(name, names)}; valid: {', '.join(names)}")
    from .spacecraft import load_spacecraft  # the presets are spacecraft descriptions (docs/spacecraft.md)

    sc = load_spacecraft(_shipped(name, names))
    return Preset(sc.name, sc.description, check_group(sc.group), sc.defaults)


def _start_file(name_or_path: str) -> tuple[Path, str]:
    """(path, name) of a start point: an existing FILE.toml, or a shipped name (``A``, case-insensitive)."""
    path = Path(name_or_path)
    names = start_names()
    valid = f"valid: {', '.join(names)}, or a FILE.toml"
    if not str(name_or_path).strip():
        raise ConfigError(f"--start is empty ('{name_or_path}'); {valid}")
    if path.is_dir():
        raise ConfigError(f"--start {name_or_path} is a directory; {valid}")
    if path.is_file():
        return path, str(path)  # an existing file wins over a shipped name
    if _shipped(name_or_path, names):
        name = _shipped(name_or_path, names)
        return config_path("starts", f"{name}.toml"), name
    if path.suffix == ".toml":
        raise ConfigError(f"--start {name_or_path}: file not found; {valid}")
    raise ConfigError(f"unknown start point '{name_or_path}'{suggest(name_or_path, names)}; {valid}")


def _read_start(name_or_path: str, table: Mapping) -> tuple[str, dict]:
    """(name, parsed TOML) of a start point, checked to set something."""
    path, name = _start_file(name_or_path)
    source = f"start {name}"
    data = read_toml(path)
    _check_top(data, ("description", "reconstructed", "design", "units"), source)
    units, si = _units_table(data, source)
    if not data.get("design") and not si:  # an empty file is a mistake, not "the preset unchanged"
        raise ConfigError(f"{source}: no [design] keys (the file sets nothing); valid: a [design] table "
                          f"of one or more of {', '.join(table)}, or SI values in [units]")
    return name, data


def load_start(name_or_path: str, spacecraft=None) -> Start:
    """Load a start point: a shipped name (``A``) or a path to a TOML file (numbers only, for listings).

    The file holds an optional ``description`` and a ``[design]`` table of
    any subset of the design keys. :func:`resolve_design` lays one over a
    spacecraft (values with units, a ``[units]`` table converted there).

    Parameters
    ----------
    name_or_path : str
        A shipped start point (``A``, ``paper-optimum``, ``fig5``) or a TOML file.
    spacecraft : Spacecraft, optional
        Whose design keys the ``[design]`` table may hold (default: the
        paper's, ``three-axis``).
    """
    table = spacecraft_of(spacecraft).parameters
    name, data = _read_start(name_or_path, table)
    source = f"start {name}"
    units, si = _units_table(data, source)
    design = _design_table(data, source, table)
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
        if key in seen:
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


def parse_set(text: str, table: Mapping | None = None) -> tuple[str, float]:
    """Parse one ``KEY=VALUE`` override into (key, float).

    Parameters
    ----------
    text : str
        The override as typed, e.g. ``"b_a=3.2"``.
    table : mapping of str to Parameter, optional
        A description's parameters: the key must be one of them (checked later,
        by :func:`resolve_design`, when not given).
    """
    key, sep, value = text.partition("=")
    key, value = key.strip(), value.strip()
    if not sep or not key or not value:
        eg = f"{next(iter(table))}=1.0" if table else "b_a=3.0"
        raise DesignError(f"malformed --set '{text}': expected KEY=VALUE, e.g. {eg}")
    if table is not None:
        _known_key(key, table)
    number = parse_finite(value, f"{key} =", DesignError, table[key].range_text if table is not None else None)
    return key, number + 0.0  # -0.0 is 0.0


def _typed_set(item, table: Mapping) -> tuple[str, float]:
    """A typed override (key, number), checked like :func:`parse_set` checks text."""
    key, value = item
    _known_key(key, table)
    rng = table[key].range_text
    if isinstance(value, (bool, str)) or not isinstance(value, (int, float)) and not hasattr(value, "__float__"):
        raise DesignError(f"{key} = {value!r} is not a number; valid: {rng}")
    number = float(value)
    if not math.isfinite(number):
        raise DesignError(f"{key} = '{number!r}' is not a finite number; valid: {rng}")
    return key, number + 0.0  # -0.0 is 0.0


def older_names(spacecraft=None, design=None, preset=None, sets=None, error: type[Exception] = ConfigError):
    """(spacecraft, design) of a library call that may spell them by their older names ``preset``/``sets``.

    ``Problem``'s names are ``spacecraft`` and ``design``; ``ggopt.evaluate``, ``sweep``, ``optimize``,
    ``pareto_front`` and ``design_yield`` took ``preset`` and ``sets`` before and still do (the same
    meaning). Both spellings of one argument at once raise ``error`` (the caller's library error).
    """
    for old, new, a, b in (("preset", "spacecraft", preset, spacecraft), ("sets", "design", sets, design)):
        if a is not None and b is not None:
            raise error(f"{old} and {new} are both given; valid: {new} alone ({old} is its older name)")
    return (spacecraft if spacecraft is not None else preset), (design if design is not None else sets)


def spacecraft_of(preset=None, group: str = "three-axis"):
    """The spacecraft ``preset`` gives: a Spacecraft as is, a description mapping built, a name or FILE.toml loaded.

    Parameters
    ----------
    preset : str, Spacecraft, mapping or None
        A mapping is a description's tables as a description file has them
        (``parameters``, ``body``, ...; docs/spacecraft.md), checked as a file is;
        its name (in error messages) is ``spacecraft``. None: the group's paper
        preset (:data:`DEFAULT_PRESETS`).
    group : str
    """
    from .spacecraft import load_spacecraft, spacecraft_from_dict

    if preset is None or type(preset) is str:  # the common case first: one cached lookup (a library call in a loop)
        return load_spacecraft(preset or DEFAULT_PRESETS[check_group(group)])
    from ggopt.core.spacecraft.description import Spacecraft

    if isinstance(preset, Spacecraft):
        return preset
    if isinstance(preset, Mapping):
        return spacecraft_from_dict(dict(preset), "spacecraft")
    return load_spacecraft(preset)


def default_start(start: str | None, preset=None, group: str = "three-axis") -> str | None:
    """``start``, or without one the spacecraft's own start point (``start`` in its file: the paper's A).

    Where the optimizing commands (optimize, pareto, yield) begin without ``--start``.

    Parameters
    ----------
    start : str or None
        The start point given, if any.
    preset : str, Spacecraft or None
        The spacecraft (:func:`spacecraft_of`).
    group : str
        Its group, for the default preset.
    """
    return start if start is not None else spacecraft_of(preset, group).start


def resolve_design(
    group: str,
    preset: str | None = None,
    start: str | None = None,
    sets: Mapping[str, float] | Iterable[str | tuple[str, float]] = (),
) -> ResolvedDesign:
    """Lay a start point and overrides over a spacecraft's defaults, and validate the result.

    Parameters
    ----------
    group : str
        One of :data:`ggopt.core.spacecraft.params.GROUPS`.
    preset : str, Spacecraft or mapping, optional
        A spacecraft description: a shipped preset (the paper's, default the
        group's own, :data:`DEFAULT_PRESETS`), a shipped description
        (``damped-boom``), a FILE.toml (docs/spacecraft.md), a
        :class:`~ggopt.core.spacecraft.description.Spacecraft` built in Python or
        a description as a mapping (:func:`spacecraft_of`). Its
        ``[parameters]`` are the design keys.
    start : str, optional
        A start point name or FILE.toml: a ``[design]`` table of some of the
        description's keys (and SI values in ``[units]``).
    sets : mapping key -> float, or iterable of (key, value) or ``"KEY=VALUE"``
        Overrides, applied last, in order (a later one for the same key wins;
        callers that take a list from one person check it with
        :func:`check_unique_sets`).

    Returns
    -------
    ResolvedDesign
        Carrying the spacecraft (``spacecraft``).
    """
    from ggopt.core.spacecraft.linear import design_batch

    from .spacecraft import _start_values

    check_group(group)
    sc = spacecraft_of(preset, group)
    table = sc.parameters
    design = sc.defaults

    def key_ok(k, where):
        _known_key(k, table, where, sc.name)

    start_name, reconstructed, conversions = None, False, []
    if start is not None:
        start_name, data = _read_start(start, table)
        values, conversions = _start_values(data, sc, f"start {start_name}", design, key_ok)
        design.update(values)
        reconstructed = bool(data.get("reconstructed", False))
    overrides = {}
    for item in (sets.items() if isinstance(sets, Mapping) else sets):
        key, value = _text_set(item, sc) if isinstance(item, str) else _typed_set(item, table)
        overrides[key] = value
    design.update(overrides)
    design_batch(sc, design)
    return ResolvedDesign(group, sc.name, start_name, design, reconstructed, overrides, conversions, spacecraft=sc)


def _text_set(text: str, sc) -> tuple[str, float]:
    """``KEY=VALUE`` of a description's key: a number in model units, or a value with a unit
    (``L=30.5 m``) for a key the description gives with one (docs/spacecraft.md "Units")."""
    from ggopt.core.environment.units import parse_quantity

    from .spacecraft import _key_value

    key, sep, value = text.partition("=")
    if sep and key.strip() in sc.parameters:
        q = parse_quantity(value.strip(), f"--set {key.strip()}")
        if q is not None:
            return key.strip(), _key_value(sc, key.strip(), q, f"--set {key.strip()}") + 0.0
    return parse_set(text, sc.parameters)
