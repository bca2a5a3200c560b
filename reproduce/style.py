"""How figures look: mathtext symbols, greyscale-safe line styles, readable log ticks.

Shared by the paper's figures (:mod:`ggopt.reproduce.figures`) and ``ggopt
plot``. Symbols follow the paper (docs/model.md section 4): b/a, b'/a,
Gamma-hat-1, Gamma-hat-2, I-hat; theta_0/e for the forced pitch.
"""

from __future__ import annotations

from ggopt.core.errors import GGoptError

#: Axis labels of design keys and objectives, in matplotlib mathtext.
LABELS = {
    "b_a": r"rod half-length $b/a$",
    "bp_a": r"yaw-rod half-length $b'/a$",
    "gamma1": r"hinge pitch damping $\hat\Gamma_1 = \Gamma_1/B_b$",
    "gamma2": r"hinge roll damping $\hat\Gamma_2 = \Gamma_2/A_{b0}$",
    "i_hat": r"coupler inertia $\hat I = I/A_{b0}$",
    "mu": r"rod mass per length $\mu$ [$m_b/a$]",
    "A_b0": r"body roll inertia $A_{b0}$ [$m_b a^2$]",
    "B_b0": r"body pitch inertia $B_{b0}$ [$m_b a^2$]",
    "C_b0": r"body yaw inertia $C_{b0}$ [$m_b a^2$]",
    "t_half": r"$t_{1/2}$ of the least-damped mode [orbits]",
    "t_half_symmetric": r"$t_{1/2}$, symmetric modes [orbits]",
    "t_half_antisymmetric": r"$t_{1/2}$, antisymmetric modes [orbits]",
    "t_half_longitudinal": r"$t_{1/2}$, pitch modes [orbits]",
    "t_half_lateral": r"$t_{1/2}$, roll-yaw modes [orbits]",
    "period": r"period of the least-damped mode [orbits]",
    "decay_rate": r"decay rate $-\max\,\mathrm{Re}\,s$ [1/rad]",
    "stable": "asymptotically stable",
    "forced_pitch": r"forced pitch $|\theta_0|/e$ [rad]",
}

#: Short symbols (legends, titles).
SYMBOLS = {"b_a": r"$b/a$", "bp_a": r"$b'/a$", "gamma1": r"$\hat\Gamma_1$", "gamma2": r"$\hat\Gamma_2$",
           "i_hat": r"$\hat I$", "mu": r"$\mu$", "A_b0": r"$A_{b0}$", "B_b0": r"$B_{b0}$", "C_b0": r"$C_{b0}$"}

#: Curves are told apart by line style and marker as well as by colour (greyscale-safe).
LINESTYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 1)))
MARKERS = ("o", "s", "^", "v", "D", "x", "P")
#: Okabe-Ito, colour-blind safe (its pale yellow replaced by Tol's wine, readable on white), black last.
COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#882255", "#000000")


def style(i: int) -> dict:
    """Line keyword arguments of the i-th curve: colour, line style and a sparse marker.

    The colour cycles with period 8 and the marker with period 7 (coprime), so
    the first 56 curves each have their own (colour, marker) pair.
    """
    return {"color": COLORS[i % len(COLORS)], "ls": LINESTYLES[i % len(LINESTYLES)],
            "marker": MARKERS[i % len(MARKERS)], "markevery": 0.1, "ms": 4}


def label(key: str, spacecraft) -> str:
    """The axis label of a column of a spacecraft's study: the paper's symbol and unit, the description's
    own words and unit, or the key.

    A description's parameter ``L = { ..., description = "boom length, a" }``
    is labelled ``boom length L [a]`` (the text after the last comma is the
    unit, docs/spacecraft.md). Text outside ``$...$`` is plain: an underscore
    is drawn as an underscore (``c_h``), never as ``c\\_h``.

    Parameters
    ----------
    key : str
        A design key or an objective (a sweep's column).
    spacecraft : Spacecraft
        The description whose study it is (the paper's presets are descriptions too).
    """
    p = spacecraft.parameters.get(key)
    if key in LABELS and (p is None or key in _PAPER_KEYS):
        return LABELS[key]
    desc = " ".join((p.description if p is not None else "").split()).replace("$", r"\$")
    if not desc:
        return key
    meaning, _, unit = desc.rpartition(", ") if ", " in desc else (desc, "", "")
    return f"{meaning} {key}" + (f" [{unit}]" if unit else "")


#: The paper's design keys: their symbols hold in every description that uses the name (docs/model.md 4).
_PAPER_KEYS = ("b_a", "bp_a", "gamma1", "gamma2", "i_hat", "mu", "A_b0", "B_b0", "C_b0")


def log_axis(ax, axis: str = "y") -> None:
    """A log axis with plain-number ticks (0.5, 1, 2, 5), and minor ticks at 2-9 when it spans < 1 decade."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    getattr(ax, f"set_{axis}scale")("log")
    a = getattr(ax, f"{axis}axis")
    a.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    a.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    a.set_minor_locator(LogLocator(base=10, subs=tuple(range(1, 10))))
    lo, hi = getattr(ax, f"get_{axis}lim")()
    if lo > 0 and hi / lo < 10:  # less than a decade: label the minor ticks too, or there are none
        a.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    else:
        a.set_minor_formatter(NullFormatter())


def dedupe_legend(ax, **kw):
    """A legend with each label once (the first handle), placed where it overlaps least."""
    handles, labels = ax.get_legend_handles_labels()
    seen, h2, l2 = set(), [], []
    for h, lab in zip(handles, labels):
        if lab not in seen and not lab.startswith("_"):
            seen.add(lab)
            h2.append(h)
            l2.append(lab)
    if h2:
        kw.setdefault("loc", "best")
        kw.setdefault("fontsize", 8)
        kw.setdefault("framealpha", 0.9)
        ax.legend(h2, l2, **kw)


# -- figures: size, resolution and format -------------------------------------------------------

#: Figure formats by file extension; the format always follows the extension.
FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}

#: Resolution of a PNG unless asked otherwise (dots per inch; vector formats ignore it).
DPI = 300

#: A publication figure: one column of a two-column page is ~3.5 in, a full width ~7 in.
SIZE = (6.4, 4.4)


class FigureFormatError(GGoptError, ValueError):
    """A figure's file name, size or resolution the figure code cannot honour."""


def figure_format(path, option: str = "-o") -> str:
    """The format of a figure file from its extension (``.png``, ``.svg``, ``.pdf``).

    Raises
    ------
    FigureFormatError
        For any other extension (``x.jpg`` is refused, not written as PNG bytes).
    """
    from pathlib import Path

    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise FigureFormatError(f"{option} {path}: unknown figure format '{suffix or '(none)'}'; "
                                f"valid: {', '.join(FORMATS)}")
    return FORMATS[suffix]


def parse_size(text: str | None, option: str = "--size") -> tuple[float, float] | None:
    """``"WxH"`` in inches (``6.4x4.4``) -> (w, h); None stays None."""
    import math

    if text is None:
        return None
    try:
        w, h = (float(x) for x in str(text).lower().split("x"))
        if not (math.isfinite(w) and math.isfinite(h) and 1.0 <= w <= 40.0 and 1.0 <= h <= 40.0):
            raise ValueError
    except ValueError:
        raise FigureFormatError(f"{option} '{text}' is invalid; valid: WxH in inches, each 1 to 40 "
                                "(e.g. 6.4x4.4)") from None
    return w, h


def check_dpi(dpi, option: str = "--dpi") -> int:
    """A resolution in dots per inch, 50 to 1200."""
    if dpi is None:
        return DPI
    if not (isinstance(dpi, (int, float)) and 50 <= dpi <= 1200):
        raise FigureFormatError(f"{option} {dpi} is out of range; valid: 50 to 1200 dots per inch")
    return int(dpi)


def new_figure(size: tuple[float, float] | None = None, default: tuple[float, float] = SIZE):
    """A matplotlib Figure on the Agg canvas (no pyplot, no global backend), constrained layout."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size or default, dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig, path, dpi: int | None = None, option: str = "-o"):
    """Write ``fig`` atomically in the format of ``path``'s extension; PNG at ``dpi`` (default 300).

    SVG and PDF keep their text as text (``svg.fonttype none``) and carry no
    timestamp, so the same figure gives the same bytes.
    """
    from ggopt.configs.files import write_bytes_atomic

    fmt = figure_format(path, option)
    kw = {"format": fmt}
    if fmt == "png":
        kw["dpi"] = check_dpi(dpi)
    else:
        kw["metadata"] = {"Date": None} if fmt == "svg" else {"CreationDate": None}
    from matplotlib import rc_context

    with rc_context({"svg.fonttype": "none", "svg.hashsalt": "ggopt"}):
        return write_bytes_atomic(path, lambda tmp: fig.savefig(tmp, **kw))


def figure_bytes(fig, fmt: str = "svg", dpi: int = 100) -> bytes:
    """The figure's bytes in memory (a report embeds them), reproducible as :func:`save_figure`."""
    import io

    from matplotlib import rc_context

    buf = io.BytesIO()
    kw = {"format": fmt}
    if fmt == "png":
        kw["dpi"] = dpi
    elif fmt == "svg":
        kw["metadata"] = {"Date": None}
    with rc_context({"svg.fonttype": "none", "svg.hashsalt": "ggopt"}):
        fig.savefig(buf, **kw)
    return buf.getvalue()
