"""Solar radiation pressure on the parts of a spacecraft, and the trim of a stabilizer rod.

SI units throughout this module (N, m, kg, s, rad), because radiation pressure
is a physical scale the nondimensional model (docs/model.md section 1) does not
have. The constants and the force laws are documented in docs/solar.md.

Force laws (docs/solar.md section 2). A surface element of area dA with outward
unit normal n, lit by photons travelling along the unit vector u
(cos theta = -u . n > 0), absorbs the fraction ``absorbed``, reflects the
fraction ``specular`` like a mirror and ``diffuse`` like a Lambertian surface:

    dF = P dA cos(theta) [ (1 - specular) u - 2 (specular cos(theta) + diffuse / 3) n ]   (2.1)

Integrated over the lit half of a thin cylinder of diameter d, per unit length
(u_perp is the part of u perpendicular to the axis):

    F / l = P d [ (1 - specular) |u_perp| u + (4/3) specular |u_perp| u_perp
                  + (pi/6) diffuse u_perp ]                                                  (2.2)

and over a sphere of radius r: F = P pi r^2 (1 + 4 diffuse / 9) u (2.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import DesignError

__all__ = [
    "SOLAR_FLUX_1AU",
    "SPEED_OF_LIGHT",
    "SOLAR_PRESSURE",
    "Optics",
    "ABSORBING",
    "plate_force",
    "cylinder_force_per_length",
    "sphere_force",
    "in_cylindrical_shadow",
    "RodTrim",
    "rod_trim",
    "rod_trim_closed_form",
]

#: Total solar irradiance at 1 AU, W/m^2 (docs/solar.md section 1).
SOLAR_FLUX_1AU = 1361.0
#: m/s, exact.
SPEED_OF_LIGHT = 299_792_458.0
#: Radiation pressure on an absorbing surface facing the sun at 1 AU, N/m^2 (about 4.54e-6).
SOLAR_PRESSURE = SOLAR_FLUX_1AU / SPEED_OF_LIGHT


@dataclass(frozen=True)
class Optics:
    """How a surface treats sunlight: fractions absorbed, reflected specularly and diffusely.

    Parameters
    ----------
    absorbed, specular, diffuse : float
        Each in [0, 1]; they must sum to 1 (to 1e-9).

    Raises
    ------
    DesignError
        A negative or non-finite fraction, or fractions that do not sum to 1.
    """

    absorbed: float = 1.0
    specular: float = 0.0
    diffuse: float = 0.0

    def __post_init__(self):
        for name in ("absorbed", "specular", "diffuse"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)) or v < 0.0 or v > 1.0:
                raise DesignError(f"optics {name} = {v!r}; valid: a fraction in [0, 1]")
        total = self.absorbed + self.specular + self.diffuse
        if abs(total - 1.0) > 1e-9:
            raise DesignError(f"optics fractions absorbed + specular + diffuse = {total!r}; valid: they sum to 1")


#: A black surface: every photon absorbed.
ABSORBING = Optics(1.0, 0.0, 0.0)


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    if not np.all(np.isfinite(norm)) or np.any(norm == 0.0):
        raise DesignError(f"{what} must be a finite, non-zero vector")
    return v / norm


def plate_force(u, normal, area: float, optics: Optics = ABSORBING, pressure: float = SOLAR_PRESSURE) -> np.ndarray:
    """Force on a flat plate, Eq. (2.1) of docs/solar.md (zero when it is lit from behind).

    Parameters
    ----------
    u : array_like, shape (..., 3)
        Direction the photons travel (from the sun), any length.
    normal : array_like, shape (..., 3)
        The lit face's outward normal, any length.
    area : float
        m^2.
    optics : Optics
    pressure : float
        N/m^2; default :data:`SOLAR_PRESSURE`.

    Returns
    -------
    ndarray, shape (..., 3)
        N.
    """
    u, n = _unit(u, "u"), _unit(normal, "normal")
    c = np.maximum(-np.sum(u * n, axis=-1, keepdims=True), 0.0)
    return pressure * area * c * ((1.0 - optics.specular) * u - 2.0 * (optics.specular * c + optics.diffuse / 3.0) * n)


def cylinder_force_per_length(u, axis, diameter: float, optics: Optics = ABSORBING,
                              pressure: float = SOLAR_PRESSURE) -> np.ndarray:
    """Force per unit length on a thin cylinder, Eq. (2.2) of docs/solar.md.

    Parameters
    ----------
    u : array_like, shape (..., 3)
        Direction the photons travel (from the sun).
    axis : array_like, shape (..., 3)
        The cylinder's axis (either sense).
    diameter : float
        m.
    optics : Optics
    pressure : float
        N/m^2.

    Returns
    -------
    ndarray, shape (..., 3)
        N/m.
    """
    u, t = _unit(u, "u"), _unit(axis, "axis")
    u_perp = u - np.sum(u * t, axis=-1, keepdims=True) * t
    s = np.linalg.norm(u_perp, axis=-1, keepdims=True)
    return pressure * diameter * ((1.0 - optics.specular) * s * u + (4.0 / 3.0) * optics.specular * s * u_perp
                                  + (math.pi / 6.0) * optics.diffuse * u_perp)


def sphere_force(u, radius: float, optics: Optics = ABSORBING, pressure: float = SOLAR_PRESSURE) -> np.ndarray:
    """Force on a sphere, Eq. (2.3) of docs/solar.md: P pi r^2 (1 + 4 diffuse / 9) along u.

    Parameters
    ----------
    u : array_like, shape (..., 3)
    radius : float
        m.
    optics : Optics
    pressure : float
        N/m^2.

    Returns
    -------
    ndarray, shape (..., 3)
        N.
    """
    return pressure * math.pi * radius**2 * (1.0 + 4.0 * optics.diffuse / 9.0) * _unit(u, "u")


def in_cylindrical_shadow(position, sun, body_radius: float) -> np.ndarray:
    """Whether a point is in a body's cylindrical shadow (docs/solar.md section 3).

    Parameters
    ----------
    position : array_like, shape (..., 3)
        The point, from the shadowing body's centre, in the same length unit as ``body_radius``.
    sun : array_like, shape (..., 3)
        Direction from the body towards the sun.
    body_radius : float

    Returns
    -------
    ndarray of bool, shape (...)
        True behind the body (``position . sun < 0``) within ``body_radius`` of the shadow's axis.
    """
    r = np.asarray(position, dtype=float)
    s = _unit(sun, "sun")
    along = np.sum(r * s, axis=-1)
    across = np.linalg.norm(r - along[..., None] * s, axis=-1)
    return (along < 0.0) & (across < body_radius)


@dataclass(frozen=True)
class RodTrim:
    """The static tilt of a hinged rod under gravity gradient, radiation and a hinge spring.

    Attributes
    ----------
    angle : float
        Trim angle, rad, positive towards the flight direction (+x) (docs/solar.md section 4).
    exists : bool
        False when no equilibrium exists below 90 degrees: the rod is blown over.
    gravity_moment, radiation_moment, spring_moment : float
        The three moments about the hinge axis at ``angle``, N m (they sum to zero when ``exists``).
    """

    angle: float
    exists: bool
    gravity_moment: float
    radiation_moment: float
    spring_moment: float

    @property
    def degrees(self) -> float:
        """The trim angle in degrees."""
        return math.degrees(self.angle)


def _rod_moments(delta, *, length, mass_per_length, diameter, omega0, hinge_offset, sun_angle, optics,
                 pressure, stiffness):
    """(gravity, radiation, spring) moments about the hinge's y axis at pitch tilt delta (docs/solar.md 4.1-4.3)."""
    L, mu = length, mass_per_length
    grav = -3.0 * omega0**2 * mu * np.sin(delta) * (hinge_offset * L**2 / 2.0 + np.cos(delta) * L**3 / 3.0)
    t = np.stack([np.sin(delta), np.zeros_like(delta), np.cos(delta)], axis=-1)
    u = np.array([math.cos(sun_angle), 0.0, math.sin(sun_angle)])
    f = cylinder_force_per_length(np.broadcast_to(u, t.shape), t, diameter, optics, pressure)
    rad = (L**2 / 2.0) * (t[..., 2] * f[..., 0] - t[..., 0] * f[..., 2])
    return grav, rad, -stiffness * delta


def rod_trim(*, length: float, mass_per_length: float, diameter: float, omega0: float,
             hinge_offset: float = 0.0, sun_angle: float = 0.0, optics: Optics = ABSORBING,
             pressure: float = SOLAR_PRESSURE, stiffness: float = 0.0) -> RodTrim:
    """Trim of a rod hinged on a body held fixed in the orbiting frame, pitch plane, large angles.

    The rod hangs along the local vertical (+z, towards the Earth) from a hinge
    ``hinge_offset`` below the spacecraft's mass centre and tilts by delta about y
    towards +x. The sun is in the orbit plane, its photons travelling along
    (cos sun_angle, 0, sin sun_angle): sun_angle 0 is sunlight across the
    undeflected rod. The trim is the smallest delta >= 0 at which the moments of
    docs/solar.md Eqs. (4.1)-(4.3) balance, found by bracketing on [0, pi/2] and
    Brent's method (no small-angle approximation).

    Parameters
    ----------
    length : float
        L, m (> 0).
    mass_per_length : float
        mu, kg/m (> 0).
    diameter : float
        d, m (>= 0).
    omega0 : float
        Orbital rate, rad/s (> 0).
    hinge_offset : float
        a, m, from the mass centre to the hinge (>= 0).
    sun_angle : float
        rad.
    optics : Optics
    pressure : float
        N/m^2.
    stiffness : float
        Hinge spring, N m/rad (>= 0; ``math.inf`` holds the rod rigid).

    Returns
    -------
    RodTrim
    """
    from scipy.optimize import brentq

    checks = {"length": (length, 0.0, False), "mass_per_length": (mass_per_length, 0.0, False),
              "diameter": (diameter, 0.0, True), "omega0": (omega0, 0.0, False),
              "hinge_offset": (hinge_offset, 0.0, True), "stiffness": (stiffness, 0.0, True)}
    for name, (v, lo, closed) in checks.items():
        ok = (v >= lo if closed else v > lo) and (math.isfinite(v) or name == "stiffness")
        if not ok:
            raise DesignError(f"{name} = {v!r}; valid: {'>=' if closed else '>'} {lo:g}" + ("" if name == "stiffness" else ", finite"))
    kw = dict(length=length, mass_per_length=mass_per_length, diameter=diameter, omega0=omega0,
              hinge_offset=hinge_offset, sun_angle=sun_angle, optics=optics, pressure=pressure)
    if math.isinf(stiffness):
        g, r, _ = _rod_moments(np.array(0.0), stiffness=0.0, **kw)
        return RodTrim(0.0, True, float(g), float(r), float(-r - g))

    def total(d):
        return float(sum(_rod_moments(np.array(d), stiffness=stiffness, **kw)))

    grid = np.linspace(0.0, math.pi / 2.0, 2049)
    vals = np.sum(_rod_moments(grid, stiffness=stiffness, **kw), axis=0)
    if vals[0] == 0.0:
        angle = 0.0
    else:
        sign = np.sign(vals[0])
        change = np.nonzero(np.sign(vals[1:]) != sign)[0]
        if sign < 0 or change.size == 0:
            # A moment pushing towards -x at delta = 0 (sun_angle beyond the rod): mirror the problem.
            if sign < 0:
                m = rod_trim(length=length, mass_per_length=mass_per_length, diameter=diameter, omega0=omega0,
                             hinge_offset=hinge_offset, sun_angle=math.pi - sun_angle, optics=optics,
                             pressure=pressure, stiffness=stiffness)
                return RodTrim(-m.angle, m.exists, -m.gravity_moment, -m.radiation_moment, -m.spring_moment)
            g, r, s = _rod_moments(np.array(math.pi / 2.0), stiffness=stiffness, **kw)
            return RodTrim(math.pi / 2.0, False, float(g), float(r), float(s))
        i = int(change[0])
        angle = brentq(total, grid[i], grid[i + 1], xtol=1e-15, rtol=1e-15, maxiter=200)
    g, r, s = _rod_moments(np.array(angle), stiffness=stiffness, **kw)
    return RodTrim(float(angle), True, float(g), float(r), float(s))


def rod_trim_closed_form(*, length: float, mass_per_length: float, diameter: float, omega0: float,
                         pressure: float = SOLAR_PRESSURE) -> float:
    """The closed-form trim of an absorbing rod hinged at the mass centre, sunlight across it.

    With the hinge at the mass centre (a = 0), sun_angle 0 and every photon
    absorbed, Eqs. (4.1)-(4.2) of docs/solar.md balance at

        tan(delta) = P d / (2 mu omega0^2 L)                                       (4.4)

    Parameters
    ----------
    length, mass_per_length, diameter, omega0, pressure : float
        As in :func:`rod_trim`.

    Returns
    -------
    float
        delta, rad.
    """
    return math.atan(pressure * diameter / (2.0 * mass_per_length * omega0**2 * length))
