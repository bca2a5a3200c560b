"""Solar radiation pressure on a whole spacecraft description: trim, pointing error, ceiling.

docs/solar.md sections 5-8. The force laws are those of :mod:`ggopt.core.environment.radiation`
(docs/solar.md section 2); this module puts them on every rod part of a
:class:`~ggopt.core.spacecraft.description.Spacecraft` and into its nonlinear equations
(:mod:`ggopt.core.spacecraft.multibody`), in the model's units (docs/model.md section 1:
masses in m_b, lengths in a, omega_0 = 1, forces in m_b a omega_0^2).

Nondimensional radiation strength. A rod of diameter d (m) and nondimensional
length L (in a) under pressure P (N/m^2) carries the resultant

    F_SI = P d (L a) f(u, t)        f: Eq. (2.2) of docs/solar.md with P = d = 1

so F / (m_b a omega_0^2) = eps d L f with eps = P / (m_b omega_0^2) in 1/m
(docs/solar.md Eq. (5.1)). The load is uniform along a straight rod, so the
resultant acts at the rod's midpoint exactly (zero moment about it). A point
force F at p enters as the generalized force Q_j = F . (dp/dq_j - dc/dq_j),
c the spacecraft's mass centre (the equations are about it; the resultant's
effect on the orbit itself is neglected).

The sun. The orbiting frame turns at -omega y (docs/model.md section 8), so a
direction s fixed in inertial space turns in the frame at +1 about y per rad
of true anomaly: s = (cos beta cos lam, sin beta, cos beta sin lam) with
lam = lam0 - gamma (Eq. (5.2)); photons travel along u = -s. The Earth's
shadow is the cylinder of docs/solar.md section 3; the spacecraft sits at
-r z from the Earth's centre (z points to the Earth), r = R_E + h.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ..errors import GGoptError
from .radiation import ABSORBING, SOLAR_PRESSURE, Optics
from ..spacecraft.description import evaluate_expr
from ..spacecraft.vectors import cross as _cross

__all__ = [
    "MU_EARTH",
    "R_EARTH",
    "GEO_ALTITUDE_KM",
    "MIN_ALTITUDE_KM",
    "SolarError",
    "RodSurface",
    "Physical",
    "orbit_rate",
    "check_altitudes",
    "radiation_strength",
    "sun_direction",
    "in_earth_shadow",
    "body_shadow_interval",
    "SolarEquations",
    "solar_params",
    "Trim",
    "trim",
    "worst_trim",
    "Pointing",
    "pointing_error",
    "check_eccentricity",
    "forced_pitch",
    "Ceiling",
    "ceiling",
    "ceiling_search",
    "ceiling_km",
]

#: Earth's gravitational parameter, m^3/s^2 (WGS 84; docs/solar.md section 1).
MU_EARTH = 398_600.4418e9
#: Earth's equatorial radius, m (WGS 84).
R_EARTH = 6_378_137.0
#: Synchronous altitude, km.
GEO_ALTITUDE_KM = 35_786.0
#: The altitudes a radiation command accepts, km: one range for every command (core/environment/units.py).
from .units import ALTITUDE_RANGE_TEXT, MAX_ALTITUDE_KM, MIN_ALTITUDE_KM, QUANTITIES, model_unit  # noqa: E402

#: Keys that :class:`SolarEquations` adds to a design's parameters (per design, shape (N,)).
EPS_KEY, RADIUS_KEY, BETA_KEY, LAMBDA_KEY, SHADOW_KEY = "srp_eps", "srp_radius", "srp_beta", "srp_lambda0", "srp_shadow"
#: The body's shadow on the rods on (1) or off (0); optional in the params (off when absent).
BODY_SHADOW_KEY = "srp_body_shadow"
SOLAR_KEYS = (EPS_KEY, RADIUS_KEY, BETA_KEY, LAMBDA_KEY, SHADOW_KEY)


class SolarError(GGoptError, ValueError):
    """A radiation request is invalid (names the parameter, the value and the valid range)."""


@dataclass(frozen=True)
class RodSurface:
    """One rod part exposed to sunlight.

    Attributes
    ----------
    body : int
        Index of its body in ``Spacecraft.bodies``.
    a, b : tuple of 3 Expr
        Its ends in the body's axes from the body's origin (a, nondimensional).
    diameter : float
        m (>= 0).
    optics : Optics
    """

    body: int
    a: tuple
    b: tuple
    diameter: float
    optics: Optics = ABSORBING


@dataclass(frozen=True)
class Physical:
    """The physical scale of a description (its ``[physical]`` table, docs/solar.md section 5).

    Attributes
    ----------
    body_mass : float
        m_b, kg (> 0).
    length : float
        a, m (> 0).
    rods : tuple of RodSurface
        Every rod part of the description, with its diameter and optics.
    hub_radius : float
        Radius of a sphere at the root body's origin that also catches light, m (0: none).
    hub_optics : Optics
    spring : str or None
        The design key that is the hinge spring (m_b a^2 omega_0^2 per rad), for springs
        given in N m/rad (:meth:`spring_value`).
    pressure : float
        Radiation pressure, N/m^2 (default docs/solar.md section 1).
    """

    body_mass: float
    length: float
    rods: tuple = ()
    hub_radius: float = 0.0
    hub_optics: Optics = ABSORBING
    spring: str | None = None
    pressure: float = SOLAR_PRESSURE
    notes: dict = field(default_factory=dict, compare=False)
    #: Why the radiation commands cannot use it ("" if they can): a rod part without a diameter.
    missing: str = field(default="", compare=False)

    def spring_value(self, stiffness_si, omega0) -> np.ndarray:
        """A hinge spring in N m/rad as the model's k = K / (m_b a^2 omega_0^2) (docs/solar.md Eq. (5.3)).

        Parameters
        ----------
        stiffness_si : float or ndarray
            N m/rad (>= 0).
        omega0 : float or ndarray
            rad/s.
        """
        return np.asarray(stiffness_si, float) / model_unit(QUANTITIES["stiffness"][0], self.body_mass, self.length,
                                                            omega0)


def check_altitudes(altitude_km) -> np.ndarray:
    """Validate circular-orbit altitudes: MIN_ALTITUDE_KM <= h < MAX_ALTITUDE_KM (core/environment/units.py); returns them as an (N,) float array.

    Raises
    ------
    SolarError
        Naming ``altitude`` and the valid range.
    """
    h = np.atleast_1d(np.asarray(altitude_km, dtype=float))
    bad = ~np.isfinite(h) | (h < MIN_ALTITUDE_KM) | (h >= MAX_ALTITUDE_KM)
    if h.size == 0 or bad.any():
        v = float(h[np.argmax(bad)]) if h.size else None
        raise SolarError(f"altitude = {v!r} km is out of range; valid: {ALTITUDE_RANGE_TEXT}")
    return h


def orbit_rate(altitude_km) -> np.ndarray:
    """omega_0 = sqrt(mu / r^3) of a circular orbit, r = R_E + h (docs/solar.md section 1), rad/s.

    Parameters
    ----------
    altitude_km : float or array_like, shape (N,)
        km, finite and >= 100.

    Returns
    -------
    ndarray, shape (N,)
    """
    r = R_EARTH + 1e3 * check_altitudes(altitude_km)
    return np.sqrt(MU_EARTH / r**3)


def radiation_strength(physical: Physical, altitude_km, pressure_scale: float = 1.0) -> np.ndarray:
    """eps = P / (m_b omega_0^2), 1/m: the nondimensional radiation strength per metre of diameter (Eq. (5.1))."""
    return pressure_scale * physical.pressure / (physical.body_mass * orbit_rate(altitude_km) ** 2)


def sun_direction(gamma, beta, lambda0) -> np.ndarray:
    """The unit vector towards the sun in the orbiting frame, Eq. (5.2) of docs/solar.md, shape (N, 3).

    Parameters
    ----------
    gamma : float or ndarray (N,)
        True anomaly, rad.
    beta : float or ndarray (N,)
        The sun's elevation above the orbit plane, rad (towards +y).
    lambda0 : float or ndarray (N,)
        The sun's in-plane angle from +x towards +z at gamma = 0, rad.
    """
    lam = np.asarray(lambda0, float) - np.asarray(gamma, float)
    beta = np.asarray(beta, float)
    lam, beta = np.broadcast_arrays(np.atleast_1d(lam), np.atleast_1d(beta))
    return np.stack([np.cos(beta) * np.cos(lam), np.sin(beta), np.cos(beta) * np.sin(lam)], -1)


def in_earth_shadow(s, radius_ratio) -> np.ndarray:
    """True where the spacecraft at -r z is in the Earth's cylindrical shadow (docs/solar.md section 3).

    Parameters
    ----------
    s : ndarray, shape (N, 3)
        Unit vector towards the sun, orbiting frame.
    radius_ratio : ndarray, shape (N,)
        r / R_E (> 1).
    """
    sz = s[..., 2]
    return (sz > 0.0) & (np.asarray(radius_ratio) ** 2 * (1.0 - sz**2) < 1.0)


def _where_less(a, b, x, y):
    """x where Re a < Re b, else y (comparisons on the real part keep complex-step derivatives)."""
    return np.where(np.real(a) < np.real(b), x, y)


def body_shadow_interval(pa, d, centre, radius, s) -> tuple[np.ndarray, np.ndarray]:
    """The part [lo, hi] of the segment pa + sigma d, 0 <= sigma <= 1, in the body's shadow (docs/solar.md section 6).

    The body is a sphere of ``radius`` at ``centre``; its shadow is the half-cylinder of that
    radius behind it along the sun line: points x with (x - centre) . s < 0 and a distance
    below ``radius`` from the line through ``centre`` along s. Analytic in complex input
    away from the shadow's edges (the comparisons use the real part).

    Parameters
    ----------
    pa, d : ndarray, shape (N, 3)
        The segment's start and its vector to the end.
    centre : ndarray, shape (N, 3)
    radius : float
        Same unit as the positions (> 0).
    s : ndarray, shape (N, 3)
        Unit vector towards the sun.

    Returns
    -------
    lo, hi : ndarray, shape (N,)
        The shaded interval of sigma; none where hi <= lo.
    """
    w = pa - centre
    wn, dn = np.sum(w * s, -1), np.sum(d * s, -1)
    w0, w1 = w - wn[:, None] * s, d - dn[:, None] * s
    A, B, C = np.sum(w1 * w1, -1), 2.0 * np.sum(w0 * w1, -1), np.sum(w0 * w0, -1) - radius**2
    par = np.real(A) <= 1e-24  # along the sun line: in the cylinder for all of it or none
    disc = B * B - 4.0 * A * C
    root = np.sqrt(np.where(np.real(disc) > 0, disc, 1.0))
    Aq = np.where(par, 1.0, A)
    c_lo = np.where(par, _where_less(C, 0.0, -np.inf, np.inf), (-B - root) / (2.0 * Aq))
    c_hi = np.where(par, _where_less(C, 0.0, np.inf, -np.inf), (-B + root) / (2.0 * Aq))
    c_hi = np.where(~par & (np.real(disc) <= 0), -np.inf, c_hi)
    dz = np.real(dn) == 0
    cut = -wn / np.where(dz, 1.0, dn)  # behind the body where wn + sigma dn < 0
    b_lo = np.where(dz, _where_less(wn, 0.0, -np.inf, np.inf), np.where(np.real(dn) < 0, cut, -np.inf))
    b_hi = np.where(dz, np.inf, np.where(np.real(dn) > 0, cut, np.inf))
    lo = _where_less(c_lo, b_lo, b_lo, c_lo)
    lo = _where_less(lo, 0.0, np.zeros_like(lo), lo)
    hi = _where_less(c_hi, b_hi, c_hi, b_hi)
    hi = _where_less(hi, 1.0, hi, np.ones_like(hi))
    return lo, hi


def _lit_part(pa, d, centre, radius, s):
    """(lit fraction, its centroid sigma) of a segment partly in the body's shadow (uniform load)."""
    lo, hi = body_shadow_interval(pa, d, centre, radius, s)
    shaded = np.real(hi) > np.real(lo)
    lo, hi = np.where(shaded, lo, 0.0), np.where(shaded, hi, 0.0)
    f = 1.0 - (hi - lo)
    dark = np.real(f) <= 1e-12
    mid = (lo * lo + 1.0 - hi * hi) / (2.0 * np.where(dark, 1.0, f))
    return np.where(dark, 0.0, f), np.where(dark, 0.5, mid)


def _cyl_shape(u, t, optics: Optics):
    """Eq. (2.2) of docs/solar.md per unit P d; analytic in complex input (for complex-step derivatives)."""
    ut = np.sum(u * t, axis=-1, keepdims=True)
    up = u - ut * t
    s = np.sqrt(np.sum(up * up, axis=-1, keepdims=True) + 1e-300)
    return ((1.0 - optics.specular) * s * u + (4.0 / 3.0) * optics.specular * s * up
            + (math.pi / 6.0) * optics.diffuse * up)


class SolarEquations:
    """A description's nonlinear equations with solar radiation forces added (docs/solar.md section 6).

    Implements the simulator's contract (:mod:`ggopt.core.analysis.simulate`): ``coordinates``,
    ``n``, ``mass_matrix``, ``forces``, ``jacobi``. The design parameters carry, per
    design, the keys of :data:`SOLAR_KEYS` (see :func:`solar_params`).

    Parameters
    ----------
    base : ggopt.core.spacecraft.multibody.NonlinearEquations
    physical : Physical
    """

    def __init__(self, base, physical: Physical):
        self.base = base
        self.physical = physical
        self.spacecraft = base.spacecraft
        self.coordinates = base.coordinates
        self.n = base.n
        cc = base._c
        self._root = list(cc.parent).index(None)  # the body the hub sphere (and its shadow) belongs to
        self._paths = []
        for rod in physical.rods:
            self._paths.append([(int(cc.rot_coord[r]), int(cc.rot_body[r]), r) for r in cc.path[rod.body]])

    @staticmethod
    def _split(params):
        return {k: v for k, v in params.items() if k not in SOLAR_KEYS and k != BODY_SHADOW_KEY}

    def _state(self, q, params):
        """(p, N, dtype, q, props, kin, M) for q, cached for the last call (the simulator asks M then F at one q)."""
        key = self._key(q, params)
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        base = self.base
        pkey = (id(params), tuple(id(v) for v in params.values()), np.asarray(q).shape[0] if np.ndim(q) > 1 else 1)
        # The last two designs' mass properties and rod ends: the trim's Newton alternates between the
        # designs (N, real) and their complex-step copies (N * joints): one entry recomputed both each call.
        held = self._props or ()
        hit = next((h for h in held if h[0] == pkey), None)
        if hit is not None:
            p, N, dtype0, props, ends = hit[1]
            dtype = np.result_type(dtype0, np.asarray(q))
            qq = np.broadcast_to(np.asarray(q).reshape(-1, self.n), (N, self.n)).astype(dtype)
        else:
            p, N, dtype, qq, props = base._setup(q, self._split(params))
            ends = [(self._vec(r.a, p, N), self._vec(r.b, p, N)) for r in self.physical.rods]
            hit = (pkey, (p, N, np.result_type(*(v for v in p.values())) if p else float, props, ends),
                   params)  # held: ids in the key stay unique while cached
        self._props = (hit,) + tuple(h for h in held if h is not hit)[:1]
        self._ends = hit[1][4]
        kin = base._c.kinematics(qq, props)
        M = base._c.mass_matrix(kin, props[0])
        out = (p, N, dtype, qq, props, kin, M)
        self._last = (key, out, params)  # holding params keeps its id from being reused
        return out

    @staticmethod
    def _key(q, params):
        q = np.asarray(q)
        return (q.shape, q.dtype.str, q.tobytes(), id(params), tuple(id(v) for v in params.values()))

    _last = None
    _props = None
    _ends = None

    @staticmethod
    def _vec(v, p, N):
        return np.stack([np.broadcast_to(evaluate_expr(e, p), (N,)).astype(float) for e in v], -1)

    def mass_matrix(self, q, params):
        """M(q), as :meth:`ggopt.core.spacecraft.multibody.NonlinearEquations.mass_matrix`."""
        return self._state(q, params)[-1]

    def jacobi(self, q, qd, params):
        """The Jacobi integral of the equations without radiation (not conserved under it)."""
        return self.base.jacobi(q, qd, self._split(params))

    def radiation_forces(self, gamma, q, params) -> np.ndarray:
        """Generalized radiation forces Q(gamma, q), shape (N, n), m_b a^2 omega_0^2 (docs/solar.md Eq. (6.1)).

        Parameters
        ----------
        gamma : float or ndarray (N,)
            True anomaly, rad.
        q : ndarray, shape (N, n)
        params : mapping
            The design keys and :data:`SOLAR_KEYS`, each (N,).
        """
        p, N, dtype, q, props, kin, _ = self._state(q, params)
        return self._radiation(gamma, p, N, dtype, kin, params)

    def _radiation(self, gamma, p, N, dtype, kin, params):
        sp = {k: np.broadcast_to(np.atleast_1d(np.asarray(params[k], float)), (N,)) for k in SOLAR_KEYS}
        s = sun_direction(np.broadcast_to(np.asarray(gamma, float), (N,)), sp[BETA_KEY], sp[LAMBDA_KEY])
        u = -s
        lit = np.where((sp[SHADOW_KEY] > 0) & in_earth_shadow(s, sp[RADIUS_KEY]), 0.0, 1.0)
        scale = sp[EPS_KEY] * lit  # (N,)
        Jc = kin.Jx[:, 0] - kin.Jr[:, 0]  # (N, 3, n): the mass centre's partial velocities
        Q = np.zeros((N, self.n), dtype)
        shade = np.broadcast_to(np.asarray(params.get(BODY_SHADOW_KEY, 0.0), float), (N,)) > 0
        shade = shade if (self.physical.hub_radius > 0.0 and shade.any()) else None

        for rod, path, (A, B) in zip(self.physical.rods, self._paths, self._ends):
            if rod.diameter == 0.0:
                continue
            k = rod.body
            R, o = kin.R[:, k], kin.o[:, k]
            pa = o + np.einsum("nij,nj->ni", R, A)
            pb = o + np.einsum("nij,nj->ni", R, B)
            d = pb - pa
            L = np.sqrt(np.sum(d * d, axis=-1, keepdims=True))
            t = d / L
            F = (scale * rod.diameter)[:, None] * L * _cyl_shape(u, t, rod.optics)
            mid = 0.5 * (pa + pb)
            if shade is not None:  # the lit part's resultant, at its centroid (the load is uniform)
                f, sc = _lit_part(pa, d, kin.o[:, self._root], self.physical.hub_radius / self.physical.length, s)
                F = F * np.where(shade, f, 1.0)[:, None]
                mid = pa + np.where(shade, sc, 0.5)[:, None] * d
            J = -Jc.copy()
            for j, rb, r in path:
                J[:, :, j] += _cross(kin.u[:, r], mid - kin.o[:, rb])
            Q = Q + np.einsum("ni,nij->nj", F, J)
        if self.physical.hub_radius > 0.0:
            ph = self.physical
            F = (scale * math.pi * ph.hub_radius**2 * (1.0 + 4.0 * ph.hub_optics.diffuse / 9.0))[:, None] * u
            Q = Q - np.einsum("ni,nij->nj", F, Jc)  # at the root's origin, which does not move with q
        return Q

    def forces(self, gamma, q, qd, params, e=0.0):
        """Everything but M q'': NonlinearEquations.forces (the same terms, one kinematics) plus Q / nu^2."""
        from ..spacecraft.multibody import _Y

        p, N, dtype, q, props, kin, M = self._state(q, params)
        cc = self.base._c
        qd = np.broadcast_to(np.asarray(qd), (N, self.n)).astype(np.result_type(dtype, qd))
        g = np.broadcast_to(np.asarray(gamma, float), (N,))
        e = np.broadcast_to(np.asarray(e, float), (N,))
        ec = 1.0 + e * np.cos(g)
        nu = ec**2
        nup = -2.0 * e * np.sin(g) * ec
        m = props[0]
        c, k = cc.joint_values(p, N, dtype)
        Omega = -nu[:, None] * _Y
        Omegadot = -(nu * nup)[:, None] * _Y
        F = cc.tau_forces(kin, m, q, nu[:, None] * qd, Omega, Omegadot, ec**3, c, k)
        F = F + self._radiation(gamma, p, N, dtype, kin, params)
        return F / (nu**2)[:, None] - (nup / nu)[:, None] * np.einsum("nij,nj->ni", M, qd)


def solar_params(design: Mapping[str, object], physical: Physical, altitude_km, *, beta: float = 0.0,
                 lambda0=0.0, shadow: bool = True, pressure_scale: float = 1.0,
                 spring_si: float | None = None, body_shadow: bool = False) -> dict[str, np.ndarray]:
    """A design batch with the radiation keys for :class:`SolarEquations`, one row per altitude.

    Parameters
    ----------
    design : mapping of str to float or (N,)
        The description's design keys (nondimensional).
    physical : Physical
    altitude_km : float or (N,)
        Circular orbit altitude, km (finite, >= 100).
    beta : float
        Sun elevation above the orbit plane, rad.
    lambda0 : float or (N,)
        The sun's in-plane angle at gamma = 0, rad (Eq. (5.2)).
    shadow : bool
        The Earth's cylindrical shadow on or off.
    pressure_scale : float
        Multiplies the radiation pressure (0: no radiation; tests halve it).
    spring_si : float, optional
        Hinge spring, N m/rad; sets the key ``physical.spring`` per altitude (Eq. (5.3)).
    body_shadow : bool
        The body's shadow on the rods (docs/solar.md section 6): the hub sphere
        (``hub_radius``) shades the rod parts behind it; nothing without a hub sphere.

    Returns
    -------
    dict of str to ndarray, shape (N,)
    """
    h = check_altitudes(altitude_km)
    if not (math.isfinite(pressure_scale) and pressure_scale >= 0):
        raise SolarError(f"pressure_scale = {pressure_scale!r}; valid: a finite number >= 0")
    if not math.isfinite(beta):
        raise SolarError(f"beta = {beta!r}; valid: a finite angle")
    lam = np.atleast_1d(np.asarray(lambda0, float))
    N = max(h.size, lam.size, *(np.atleast_1d(np.asarray(v)).size for v in design.values()))
    out = {k: np.broadcast_to(np.atleast_1d(np.asarray(v, float)), (N,)).copy() for k, v in design.items()}
    h = np.broadcast_to(h, (N,))
    out[EPS_KEY] = np.broadcast_to(radiation_strength(physical, h, pressure_scale), (N,)).copy()
    out[RADIUS_KEY] = (R_EARTH + 1e3 * h) / R_EARTH
    out[BETA_KEY] = np.full(N, float(beta))
    out[LAMBDA_KEY] = np.broadcast_to(lam, (N,)).copy()
    out[SHADOW_KEY] = np.full(N, 1.0 if shadow else 0.0)
    out[BODY_SHADOW_KEY] = np.full(N, 1.0 if body_shadow else 0.0)
    if spring_si is not None:
        if physical.spring is None:
            raise SolarError("spring: the description's [physical] table names no spring key; "
                             "valid: physical.spring = a design key")
        if not (math.isfinite(spring_si) and spring_si >= 0):
            raise SolarError(f"spring = {spring_si!r} N m/rad; valid: a finite number >= 0")
        out[physical.spring] = physical.spring_value(spring_si, orbit_rate(h))
    return out


# -- trim ----------------------------------------------------------------------------

@dataclass(frozen=True)
class Trim:
    """Static equilibria of the rods with the hub held in the orbiting frame, N cases.

    Attributes
    ----------
    q : ndarray, shape (N, n)
        The equilibrium coordinates, rad (hub's zero); NaN where none was found.
    exists : ndarray of bool, shape (N,)
        False where the continuation from zero radiation met no equilibrium (the rods blown over
        beyond 90 degrees, or a fold).
    tilt : ndarray, shape (N, R)
        Each rod part's angle from its rest direction, rad (NaN where not ``exists``).
    strength_reached : ndarray, shape (N,)
        The fraction of the radiation at which the continuation stopped (1 where it exists).
    """

    q: np.ndarray
    exists: np.ndarray
    tilt: np.ndarray
    strength_reached: np.ndarray

    @property
    def angle(self) -> np.ndarray:
        """The largest rod tilt, rad, shape (N,); NaN where no equilibrium exists."""
        return np.max(self.tilt, axis=1) if self.tilt.shape[1] else np.zeros(self.tilt.shape[0])


def _joint_residual(eqs: SolarEquations, params, joints, q):
    F = eqs.forces(0.0, q, np.zeros_like(q), params, 0.0)
    return F[:, joints]


def _rod_tilts(eqs: SolarEquations, params, q):
    base = eqs.base
    cc = base._c
    p, N, dtype, q, props = base._setup(q, eqs._split(params))
    kin = cc.kinematics(q, props)
    out = np.zeros((N, len(eqs.physical.rods)))
    for i, rod in enumerate(eqs.physical.rods):
        A = np.stack([np.broadcast_to(evaluate_expr(e, p), (N,)) for e in rod.a], -1)
        B = np.stack([np.broadcast_to(evaluate_expr(e, p), (N,)) for e in rod.b], -1)
        d0 = B - A
        d0 = d0 / np.linalg.norm(d0, axis=-1, keepdims=True)
        par = kin.R[:, cc.parent[rod.body]] if cc.parent[rod.body] is not None else np.eye(3)[None]
        rest = np.einsum("nij,nj->ni", np.broadcast_to(par, (N, 3, 3)), d0)  # its direction with its joint at zero
        now = np.einsum("nij,nj->ni", kin.R[:, rod.body], d0)
        out[:, i] = np.arccos(np.clip(np.sum(rest * now, -1), -1.0, 1.0))
    return out


def _trim_newton(eqs, base_p: dict, eps: np.ndarray, joints: np.ndarray, scale: np.ndarray, idx: np.ndarray,
                 target: np.ndarray, q0: np.ndarray, tol: float, max_tilt: float):
    """Newton on the joints' generalized forces at the radiation strength ``target`` x eps (designs ``idx``).

    The Jacobian is exact to rounding by complex step; a step moves at most 0.2 rad. Returns the
    configurations and which converged with every rod tilted at most ``max_tilt``.
    """
    nj = joints.size
    eye = np.eye(nj)
    sub = {k: v[idx] for k, v in base_p.items()}
    sub[EPS_KEY] = eps[idx] * target
    qq = q0.copy()
    m = idx.size
    tiled = {k: np.repeat(v, nj) for k, v in sub.items()}
    ok = np.zeros(m, bool)
    converged = False
    for _ in range(25):
        r = _joint_residual(eqs, sub, joints, qq)
        ok = np.all(np.abs(r) <= tol * scale[idx], axis=1)
        if ok.all():
            converged = True  # r and ok are those of qq: no need to evaluate them again below
            break
        qc = np.repeat(qq.astype(complex), nj, axis=0)
        qc[:, joints] += 1j * 1e-30 * np.tile(eye, (m, 1))
        Jm = np.imag(_joint_residual(eqs, tiled, joints, qc)).reshape(m, nj, nj) / 1e-30
        Jm = np.swapaxes(Jm, 1, 2)
        with np.errstate(all="ignore"):
            try:
                dq = np.linalg.solve(Jm, -r[..., None])[..., 0]
            except np.linalg.LinAlgError:
                dq = np.stack([np.linalg.lstsq(a, -b, rcond=None)[0] for a, b in zip(Jm, r)])
        dq[~np.isfinite(dq)] = 0.0
        big = np.max(np.abs(dq), axis=1)
        dq *= np.minimum(1.0, 0.2 / np.maximum(big, 1e-300))[:, None]
        qq[:, joints] += np.where(ok[:, None], 0.0, dq)
    if not converged:
        r = _joint_residual(eqs, sub, joints, qq)
        ok = np.all(np.abs(r) <= tol * scale[idx], axis=1)
    tilt = _rod_tilts(eqs, sub, qq)
    ok &= np.all(tilt <= max_tilt, axis=1) & np.isfinite(qq).all(axis=1)
    ok &= _statically_stable(eqs, tiled, joints, qq)
    return qq, ok


def _statically_stable(eqs, tiled, joints, qq) -> np.ndarray:
    """Whether each equilibrium restores: every eigenvalue of dQ/dq (the joints' generalized forces
    against their angles, by complex step) has a negative real part, to 1e-9 of the largest.

    A continuation step that lands on another branch (an unstable equilibrium, e.g. a rod pointing
    into the sun) is refused, so the branch from the unloaded equilibrium ends at its fold, where
    the rods are blown over (docs/solar.md section 7).
    """
    nj, m = joints.size, qq.shape[0]
    good = np.isfinite(qq).all(axis=1)
    qc = np.repeat(np.where(good[:, None], qq, 0.0).astype(complex), nj, axis=0)
    qc[:, joints] += 1j * 1e-30 * np.tile(np.eye(nj), (m, 1))
    Jm = np.swapaxes(np.imag(_joint_residual(eqs, tiled, joints, qc)).reshape(m, nj, nj) / 1e-30, 1, 2)
    ev = np.linalg.eigvals(np.where(np.isfinite(Jm), Jm, 0.0))
    size = np.max(np.abs(ev), axis=1)
    return good & np.all(ev.real < 1e-9 * size[:, None], axis=1)


def trim(eqs: SolarEquations, params: Mapping[str, np.ndarray], *, tol: float = 1e-11, max_tilt: float = math.pi / 2,
         min_step: float = 1e-4) -> Trim:
    """Static equilibrium of the joints under gravity gradient, radiation and springs (docs/solar.md section 7).

    The hub is held at phi = theta = psi = 0 in the orbiting frame; the sun is fixed at
    gamma = 0 (its direction from the keys ``srp_beta`` and ``srp_lambda0``). Newton's
    method on the joints' generalized forces (Jacobian by complex step), continued in
    the radiation strength from 0 to 1 with an adaptive step, so that large angles are
    reached on the branch that starts at the unloaded equilibrium. Where the step
    falls below ``min_step`` or a rod passes ``max_tilt``, no equilibrium exists: a result.

    Parameters
    ----------
    eqs : SolarEquations
    params : mapping of str to ndarray (N,)
        From :func:`solar_params` (the shadow key is ignored: the sun is held lit).
    tol : float
        Residual tolerance on each joint's generalized force, relative to its diagonal of M at q = 0.

    Returns
    -------
    Trim
    """
    joints = np.arange(3, eqs.n)
    base_p = {k: np.atleast_1d(np.asarray(v, float)) for k, v in params.items()}
    N = max(v.shape[0] for v in base_p.values())
    base_p = {k: np.broadcast_to(v, (N,)).copy() for k, v in base_p.items()}
    base_p[SHADOW_KEY] = np.zeros(N)
    eps = base_p[EPS_KEY].copy()
    nj = joints.size
    q = np.zeros((N, eqs.n))
    if nj == 0:
        return Trim(q, np.ones(N, bool), np.zeros((N, 0)), np.ones(N))
    Mq = eqs.mass_matrix(q, base_p)
    scale = np.abs(np.einsum("nii->ni", Mq)[:, joints]).real  # each joint's own inertia (a light rod's forces are small)
    sigma = np.zeros(N)
    step = np.full(N, 0.1)
    alive = np.ones(N, bool)
    while True:
        todo = np.flatnonzero(alive & (sigma < 1.0))
        if todo.size == 0:
            break
        target = np.minimum(1.0, sigma[todo] + step[todo])
        qn, ok = _trim_newton(eqs, base_p, eps, joints, scale, todo, target, q[todo], tol, max_tilt)
        good, bad = todo[ok], todo[~ok]
        q[good] = qn[ok]
        sigma[good] = target[ok]
        step[good] = np.minimum(step[good] * 1.5, 0.25)
        step[bad] *= 0.25
        alive[bad[step[bad] < min_step]] = False
    exists = alive & (sigma >= 1.0)
    tilt = _rod_tilts(eqs, base_p, q)
    q = np.where(exists[:, None], q, np.nan)
    tilt = np.where(exists[:, None], tilt, np.nan)
    return Trim(q, exists, tilt, sigma)


def worst_trim(eqs: SolarEquations, params: Mapping[str, np.ndarray], directions: int = 24) -> tuple[Trim, np.ndarray]:
    """The trim over ``directions`` in-plane sun angles lam0 = 2 pi j / directions, per case (docs/solar.md 7.2).

    Returns
    -------
    trims : Trim
        Shape (N * directions,) in case-major order.
    worst : ndarray, shape (N,)
        The largest rod tilt over the directions, rad; NaN where some direction has no
        equilibrium (the rods are blown over for part of the orbit).
    """
    if not (isinstance(directions, int) and directions >= 1):
        raise SolarError(f"directions = {directions!r}; valid: an integer >= 1")
    p = {k: np.atleast_1d(np.asarray(v, float)) for k, v in params.items()}
    N = max(v.shape[0] for v in p.values())
    lam = 2.0 * np.pi * np.arange(directions) / directions
    big = {k: np.repeat(np.broadcast_to(v, (N,)), directions) for k, v in p.items()}
    big[LAMBDA_KEY] = np.tile(lam, N)
    t = trim(eqs, big)
    a = t.angle.reshape(N, directions)
    worst = np.where(np.isnan(a).any(axis=1), np.nan, np.nanmax(np.where(np.isnan(a), -1.0, a), axis=1))
    return t, worst


# -- pointing error over an orbit ---------------------------------------------------

@dataclass(frozen=True)
class Pointing:
    """The steady periodic motion under the turning sun, N cases (docs/solar.md section 8).

    Attributes
    ----------
    peak : ndarray, shape (N, 3)
        Peak |phi|, |theta|, |psi| over the last orbit, rad.
    error : ndarray, shape (N,)
        The largest of the three, rad (inf where the body tumbled).
    periodicity : ndarray, shape (N,)
        max |x(end) - x(end - 1 orbit)|: how far from periodic the last orbit is (rad, rad/rad).
    tumbled : ndarray of bool, shape (N,)
    orbits : float
    eccentricity : float
        The orbit's eccentricity E whose forced pitch is added into the pitch peak.
    forced_pitch : ndarray, shape (N,)
        The pitch added, E |theta0|/e, rad (zeros for E = 0; inf where pitch is not stable).
    """

    peak: np.ndarray
    error: np.ndarray
    periodicity: np.ndarray
    tumbled: np.ndarray
    orbits: float
    eccentricity: float = 0.0
    forced_pitch: np.ndarray = None


def check_eccentricity(eccentricity) -> float:
    """Validate an orbit eccentricity: finite, 0 <= E < 1; returns it as a float.

    Raises
    ------
    SolarError
        Naming ``eccentricity`` and the valid range.
    """
    e = float(eccentricity)
    if not (math.isfinite(e) and 0.0 <= e < 1.0):
        raise SolarError(f"eccentricity = {e!r} is out of range; valid: 0 <= E < 1")
    return e + 0.0


def forced_pitch(eqs: SolarEquations, params: Mapping[str, np.ndarray]) -> np.ndarray:
    """|theta0|/e of each case's design, rad per unit eccentricity (docs/model.md sections 3.2 and 8.2).

    The linearized spacecraft's steady pitch under the first-order eccentricity forcing
    (:meth:`ggopt.core.analysis.evaluate.Evaluation.forced_pitch`), with the case's own design
    keys (a spring given in N m/rad is the model's k at that altitude, Eq. (5.3)).

    Parameters
    ----------
    eqs : SolarEquations
    params : mapping of str to ndarray (N,)
        From :func:`solar_params`.
    """
    from ..analysis.evaluate import evaluate

    design = {k: np.atleast_1d(np.asarray(v, float)) for k, v in eqs._split(params).items()}
    return np.asarray(evaluate("three-axis", design, spacecraft=eqs.spacecraft).forced_pitch(), float)


def _shoot_polish(eqs, p, x, ok, iterations, rtol, samples, peak, per, limit):
    """Newton on x(2 pi; x) = x from the simulation's end state (docs/solar.md section 8), where it helps."""
    from ..analysis.floquet import FloquetError, shoot

    from ..analysis import compiled

    idx = np.flatnonzero(ok)
    sub = {k: v[idx] for k, v in p.items()}
    xx = x[idx].copy()
    m = xx.shape[1]
    if compiled.enabled() and compiled.pack_design(eqs, sub) is not None:
        return _chord_polish(eqs, sub, idx, xx, iterations, rtol, samples, peak, per, limit)
    try:
        for _ in range(iterations):
            sh = shoot(eqs, sub, xx, 0.0, rtol=rtol)
            r = sh.x_end - xx
            dx = np.linalg.solve(sh.monodromy - np.eye(m), -r[..., None])[..., 0]
            dx[~np.isfinite(dx)] = 0.0
            dx *= np.minimum(1.0, 0.2 / np.maximum(np.max(np.abs(dx), axis=1), 1e-300))[:, None]
            xx = xx + dx
        sh = shoot(eqs, sub, xx, 0.0, rtol=rtol, samples=samples + 1)
    except (FloquetError, np.linalg.LinAlgError):
        return peak, per
    new_per = np.max(np.abs(sh.x_end - xx), axis=1)
    new_peak = np.max(np.abs(sh.samples[:, :, :3]), axis=1)
    better = (new_per < per[idx]) & np.isfinite(new_per) & (np.max(new_peak, axis=1) < limit)
    peak, per = peak.copy(), per.copy()
    peak[idx[better]] = new_peak[better]
    per[idx[better]] = new_per[better]
    return peak, per


def _chord_polish(eqs, sub, idx, xx, iterations, rtol, samples, peak, per, limit):
    """:func:`_shoot_polish` by the chord method on the compiled kernels.

    One variational shot (:func:`ggopt.core.analysis.floquet.shoot`) gives Phi - I at the
    simulation's end state, the first step is Newton's, the later ones reuse it; each
    step's residual and the measured orbit come from integrating the state alone
    (:func:`ggopt.core.analysis.compiled.integrate`), a fraction of a variational shot.
    """
    from ..analysis import compiled
    from ..analysis.floquet import FloquetError, shoot

    m = xx.shape[1]
    zero = np.zeros(idx.size)
    grid = np.linspace(0.0, 2.0 * math.pi, samples + 1)
    try:
        sh = shoot(eqs, sub, xx, zero, rtol=rtol)
        A = sh.monodromy - np.eye(m)
        r = sh.x_end - xx
        new_per = np.full(idx.size, np.inf)
        new_peak = np.full((idx.size, 3), np.inf)
        # the chord converges linearly where Newton does quadratically: up to 4 state-only steps per
        # Newton iteration asked (each a fraction of a variational shot), while the residual shrinks
        for _ in range(4 * iterations):
            dx = np.linalg.solve(A, -r[..., None])[..., 0]
            dx[~np.isfinite(dx)] = 0.0
            dx *= np.minimum(1.0, 0.2 / np.maximum(np.max(np.abs(dx), axis=1), 1e-300))[:, None]
            xx = xx + dx
            Y, status = compiled.integrate(eqs, sub, xx, zero, grid, rtol=rtol, atol=rtol * 1e-3)[:2]
            r = np.where((status == 0)[:, None], Y[:, -1] - xx, np.nan)
            pr = np.max(np.abs(r), axis=1)
            gain = np.isfinite(pr) & (pr < new_per)
            if not gain.any():
                break
            new_peak[gain] = np.max(np.abs(Y[gain, :, :3]), axis=1)
            shrink = pr[gain] < 0.5 * new_per[gain]
            new_per[gain] = pr[gain]
            if not shrink.any():
                break
    except (FloquetError, np.linalg.LinAlgError):
        return peak, per
    better = (new_per < per[idx]) & np.isfinite(new_per) & (np.max(new_peak, axis=1) < limit)
    peak, per = peak.copy(), per.copy()
    peak[idx[better]] = new_peak[better]
    per[idx[better]] = new_per[better]
    return peak, per


def pointing_error(eqs: SolarEquations, params: Mapping[str, np.ndarray], *, orbits: float = 6.0,
                   rtol: float = 1e-6, samples_per_orbit: int = 180, limit_deg: float = 90.0,
                   shoot: int = 0, eccentricity: float = 0.0) -> Pointing:
    """Peak body roll, pitch, yaw of the steady motion under the orbiting sun (docs/solar.md section 8).

    Starts from the joints' trim with the sun where it is at gamma = 0 and the hub at rest,
    integrates ``orbits`` orbits of the nonlinear equations with radiation (and the shadow
    if on) by :func:`ggopt.core.analysis.simulate.simulate`, and measures the last orbit. The
    damping removes the start's transient; ``periodicity`` says how well.

    Parameters
    ----------
    eqs : SolarEquations
    params : mapping of str to ndarray (N,)
        From :func:`solar_params`.
    orbits : float
        Length of the run (>= 2).
    rtol : float
        The integrator's relative tolerance.
    limit_deg : float
        A hub angle (roll, pitch or yaw) reaching this stops that case (``tumbled``, error
        inf): a result, and what keeps a ceiling search cheap. The joints' limit is 90 deg
        (a rod blown over), whatever this is: a rod's trim is not a pointing error.
    shoot : int
        Newton iterations of shooting for the periodic motion (:func:`ggopt.core.analysis.floquet.shoot`)
        from the simulation's end; kept where they make the last orbit more periodic.
    eccentricity : float
        0 <= E < 1: the orbit's forced pitch E |theta0|/e (:func:`forced_pitch`) is added to
        the simulated pitch peak, a linear superposition bounded by the sum of the peaks
        (docs/solar.md section 8); E = 0 is the circular result exactly.

    Returns
    -------
    Pointing
    """
    from ..analysis.simulate import simulate

    ecc = check_eccentricity(eccentricity)

    if not (math.isfinite(orbits) and orbits >= 2):
        raise SolarError(f"orbits = {orbits!r}; valid: a finite number >= 2")
    p = {k: np.atleast_1d(np.asarray(v, float)) for k, v in params.items()}
    N = max(v.shape[0] for v in p.values())
    p = {k: np.broadcast_to(v, (N,)).copy() for k, v in p.items()}
    t = trim(eqs, p)
    q0 = np.where(np.isfinite(t.q), t.q, 0.0)
    x0 = np.concatenate([q0, np.zeros_like(q0)], axis=1)
    lim = np.full(eqs.n, BLOWN_OVER_DEG)  # a joint: a rod blown over (section 7); the hub: the limit asked
    lim[:3] = limit_deg
    sim = simulate(eqs, p, x0, orbits, 0.0, rtol=rtol, samples_per_orbit=samples_per_orbit, tumble_deg=lim)
    k = samples_per_orbit
    last = sim.x[:, -(k + 1):, :3]
    peak = np.max(np.abs(last), axis=1)
    per = np.max(np.abs(sim.x[:, -1] - sim.x[:, -(k + 1)]), axis=1)
    tumbled = sim.tumbled.copy()
    if shoot and (~tumbled).any():
        peak, per = _shoot_polish(eqs, p, sim.x[:, -1], ~tumbled, shoot, rtol, k, peak, per, math.radians(limit_deg))
    fp = np.zeros(N)
    if ecc > 0.0:
        fp = ecc * forced_pitch(eqs, p)
        peak = peak.copy()
        peak[:, 1] = peak[:, 1] + fp
    err = np.where(tumbled, np.inf, np.max(peak, axis=1))
    peak = np.where(tumbled[:, None], np.inf, peak)
    per = np.where(tumbled, np.nan, per)
    return Pointing(peak, err, per, tumbled, float(orbits), ecc, fp)


# -- ceiling -----------------------------------------------------------------------

@dataclass(frozen=True)
class Ceiling:
    """The altitude above which the peak pointing error exceeds a budget (docs/solar.md section 8).

    The ceiling is the lowest altitude h* of the searched range such that the error exceeds
    the budget at every grid altitude above h*: the last crossing from within the budget to
    over it. Lower crossings bound *windows* where the error exceeds the budget below the
    ceiling (a non-monotone error).

    Attributes
    ----------
    ceiling_km : float
        The last upward crossing, interpolated linearly in log altitude between its refined
        bracket; ``inf`` if the error is within the budget at the range's top (no ceiling in
        the range, though there may be windows), ``nan`` if it exceeds it everywhere.
    bracket : tuple of float
        The grid altitudes either side of the ceiling, km.
    altitudes : ndarray, shape (K,)
        Every altitude simulated, ascending, km.
    errors : ndarray, shape (K,)
        Peak pointing error at each altitude, rad.
    budget : float
        rad.
    periodicity : ndarray, shape (K,)
        :attr:`Pointing.periodicity` at each altitude (NaN where stopped over budget).
    crossings : tuple of (float, str)
        Every crossing of the budget found, ascending: (altitude km, ``"up"`` or ``"down"``),
        ``"up"`` where the error rises over the budget with altitude.
    windows : tuple of (float, float)
        The altitude intervals below the ceiling where the error exceeds the budget, km (a
        window that starts at the range's bottom starts at ``altitudes[0]``).
    """

    ceiling_km: float
    bracket: tuple
    altitudes: np.ndarray
    errors: np.ndarray
    budget: float
    periodicity: np.ndarray = None
    crossings: tuple = ()
    windows: tuple = ()


def _over(errors, budget) -> np.ndarray:
    """Over the budget (NaN, e.g. a failed case, counts as over)."""
    return ~(np.asarray(errors) <= budget)


def _crossing_at(h0, h1, e0, e1, budget) -> float:
    """The budget's crossing between two grid altitudes: a power law e ~ h^k through both (linear in log
    error against log altitude; linear in the error where one is 0), the log middle where one is inf or NaN."""
    if not (math.isfinite(e0) and math.isfinite(e1)) or e1 == e0:
        return float(np.sqrt(h0 * h1))
    if e0 > 0 and e1 > 0:
        f = (math.log(budget) - math.log(e0)) / (math.log(e1) - math.log(e0))
    else:
        f = (budget - e0) / (e1 - e0)
    f = min(1.0, max(0.0, f))
    return float(np.exp(np.log(h0) + f * (np.log(h1) - np.log(h0))))


def _classify(h, e, budget):
    """(ceiling, bracket, crossings, windows) of an ascending grid (the definitions of :class:`Ceiling`)."""
    over = _over(e, budget)
    idx = np.flatnonzero(over[1:] != over[:-1])
    crossings = tuple((_crossing_at(h[i], h[i + 1], e[i], e[i + 1], budget), "up" if over[i + 1] else "down")
                      for i in idx)
    if not over[-1]:
        ceil, bracket, below = math.inf, (float(h[-1]), math.inf), crossings
    elif idx.size == 0:
        ceil, bracket, below = math.nan, (0.0, float(h[0])), ()
    else:
        j = int(idx[-1])
        ceil, bracket, below = crossings[-1][0], (float(h[j]), float(h[j + 1])), crossings[:-1]
    edges = ([float(h[0])] if over[0] else []) + [c for c, _ in below]
    windows = tuple((edges[k], edges[k + 1]) for k in range(0, len(edges) - 1, 2))
    return ceil, bracket, crossings, windows


def ceiling_search(error_fn, budget: float, lo_km: float, hi_km: float, *, points: int = 8, rounds: int = 2,
                   split: int = 3, progress=None) -> Ceiling:
    """The ceiling and every crossing of ``budget`` by an error law over altitude (docs/solar.md section 8).

    Scans ``points`` altitudes evenly in log from ``lo_km`` to ``hi_km`` (one batch), then
    refines every bracket where the error crosses the budget by ``rounds`` rounds of
    k-section: ``split`` altitudes evenly in log inside each bracket, all brackets in one
    batch (bisection is ``split = 1``). Each crossing is then interpolated linearly in log
    altitude between its refined bracket. A crossing pair closer together than the scan's
    spacing (a window narrower than one step) can be missed; the scan is what sees it.

    Parameters
    ----------
    error_fn : callable
        Altitudes (K,) km -> (errors (K,) rad, periodicity (K,)); inf or NaN count as over.
    budget : float
        rad (> 0).
    lo_km, hi_km : float
        The range searched, km (100 <= lo < hi).
    points : int
        Scan altitudes (>= 3).
    rounds, split : int
        Refinement rounds (>= 0) and altitudes per bracket per round (>= 1).
    progress : callable, optional
        ``progress(altitudes_done, round)`` after the scan (round 0) and after each refinement round.

    Returns
    -------
    Ceiling
    """
    if not (math.isfinite(budget) and budget > 0):
        raise SolarError(f"budget = {budget!r} rad; valid: a finite angle > 0")
    check_altitudes([lo_km, hi_km])
    if not hi_km > lo_km:
        raise SolarError(f"altitude range {lo_km:g}:{hi_km:g} km; valid: LO < HI")
    for name, v, least in (("points", points, 3), ("rounds", rounds, 0), ("split", split, 1)):
        if not (isinstance(v, int) and v >= least):
            raise SolarError(f"{name} = {v!r}; valid: an integer >= {least}")
    h = np.geomspace(lo_km, hi_km, points)
    e, per = (np.asarray(a, float) for a in error_fn(h))
    if progress is not None:
        progress(len(h), 0)
    for k in range(rounds):
        over = _over(e, budget)
        idx = np.flatnonzero(over[1:] != over[:-1])
        if idx.size == 0:
            break
        new = np.concatenate([np.geomspace(h[i], h[i + 1], split + 2)[1:-1] for i in idx])
        en, pn = (np.asarray(a, float) for a in error_fn(new))
        h, e, per = np.concatenate([h, new]), np.concatenate([e, en]), np.concatenate([per, pn])
        order = np.argsort(h)
        h, e, per = h[order], e[order], per[order]
        if progress is not None:
            progress(len(h), k + 1)
    ceil, bracket, crossings, windows = _classify(h, e, budget)
    return Ceiling(ceil, bracket, h, e, budget, per, crossings, windows)


def ceiling(eqs: SolarEquations, design: Mapping[str, object], physical: Physical, budget: float, *,
            lo_km: float = 500.0, hi_km: float = 40_000.0, points: int = 8, rounds: int = 2, split: int = 3,
            beta: float = 0.0, shadow: bool = True, spring_si: float | None = None, orbits: float = 3.0,
            rtol: float = 1e-6, shoot: int = 2, eccentricity: float = 0.0, body_shadow: bool = False,
            progress=None) -> Ceiling:
    """The ceiling for one design: :func:`ceiling_search` on :func:`pointing_error` over altitude.

    A case whose hub angle passes twice the budget is stopped there (it is over budget;
    :func:`pointing_error`'s ``limit_deg``), which keeps the search cheap.

    Parameters
    ----------
    eqs : SolarEquations
    design : mapping of str to float
        The description's design keys (one design).
    physical : Physical
    budget : float
        rad (> 0).
    lo_km, hi_km, points, rounds, split
        The search (:func:`ceiling_search`).
    beta, shadow, spring_si, body_shadow
        As in :func:`solar_params`.
    orbits, rtol, shoot, eccentricity : float, float, int, float
        As in :func:`pointing_error` (simulated orbits, tolerance, shooting iterations, the
        orbit's eccentricity whose forced pitch is added).
    progress : callable, optional
        As in :func:`ceiling_search`.

    Returns
    -------
    Ceiling
    """
    check_eccentricity(eccentricity)
    limit = min(math.degrees(2.0 * budget), 90.0) if math.isfinite(budget) else 90.0

    def error_fn(h):
        p = solar_params(design, physical, h, beta=beta, shadow=shadow, spring_si=spring_si, body_shadow=body_shadow)
        pe = pointing_error(eqs, p, orbits=orbits, rtol=rtol, limit_deg=limit, shoot=shoot, eccentricity=eccentricity)
        return pe.error, pe.periodicity

    return ceiling_search(error_fn, budget, lo_km, hi_km, points=points, rounds=rounds, split=split, progress=progress)


# -- the figures of an Evaluation that ggopt.core.objectives.solar registers (docs/solar.md, "Objectives") --

#: The default altitude of ``trim_angle`` and ``pointing_error``, km (4000 statute miles, the paper's figure).
OBJECTIVE_ALTITUDE_KM = 6437.0
#: The altitude range of ``trim_angle@ALT`` and ``pointing_error@ALT``: MIN_ALTITUDE_KM <= ALT < this, km.
OBJECTIVE_MAX_ALTITUDE_KM = MAX_ALTITUDE_KM
#: The value the continuous and constraint forms of ``trim_angle`` give where the rods are blown over, deg.
BLOWN_OVER_DEG = 90.0


#: The default budget of ``ceiling_km``, deg, and its range: 0 < MIN <= BUDGET < MAX (twice it, the search's stop, < 90).
CEILING_BUDGET_DEG, CEILING_MIN_BUDGET_DEG, CEILING_MAX_BUDGET_DEG = 5.0, 0.01, 45.0
#: The fixed search of ``ceiling_km@BUDGET`` (docs/solar.md, "Objectives"): the range, beta 0, the Earth's
#: shadow, the design's own springs, and a cheaper scan and simulation than ``ggopt solar ceiling``'s defaults.
CEILING_OBJECTIVE = {"lo_km": 500.0, "hi_km": 40_000.0, "points": 6, "rounds": 2, "orbits": 2.0, "shoot": 1}
#: Ceilings kept per description (the oldest is dropped first).
CEILING_CACHE_SIZE = 512


def _objective_setup(ev, name: str, altitude_km: float):
    """The SolarEquations and params of an Evaluation's designs at ``altitude_km`` (ObjectiveError if no scale)."""
    sc, ph, eqs = _objective_scale(ev, name)
    return eqs, solar_params(dict(ev.params), ph, altitude_km, shadow=False)


def _objective_scale(ev, name: str):
    """(description, Physical, SolarEquations) of an Evaluation (ObjectiveError without a [physical] table)."""
    from ..errors import ObjectiveError
    from ..spacecraft.multibody import nonlinear_equations

    sc = ev.spacecraft
    if not sc.physical:
        raise ObjectiveError(f"objective '{name}' needs a spacecraft description with a [physical] table; "
                             f"{sc.name} has no [physical] table (no size, so no solar pressure); valid: e.g. the shipped "
                             "typical-rod")
    from .physical import parse_physical  # it imports this module

    try:
        ph = parse_physical(sc)  # the table parsed once, when the description was loaded
    except GGoptError as exc:
        raise ObjectiveError(f"objective '{name}': {exc}") from None
    return sc, ph, SolarEquations(nonlinear_equations(sc), ph)


def ceiling_km(ev, budget_deg: float = CEILING_BUDGET_DEG, name: str = "ceiling_km") -> np.ndarray:
    """The ceiling of each design, km: :func:`ceiling` with the fixed search :data:`CEILING_OBJECTIVE`.

    One search per design (about 6 + 6 x crossings simulated altitudes), cached per
    description and design values, so an optimizer's repeated or a sweep's duplicate
    designs cost nothing the second time.

    Parameters
    ----------
    ev : Evaluation
        N designs of a spacecraft description with a ``[physical]`` table.
    budget_deg : float
        The peak pointing error allowed, deg.
    name : str
        The objective's name, for the error message.

    Returns
    -------
    ndarray, shape (N,)
        km; inf where the error stays within the budget up to the range's top, NaN where it
        exceeds it over the whole range (docs/solar.md section 8).
    """
    from ..spacecraft.description import derived

    sc, ph, eqs = _objective_scale(ev, name)
    cache = derived(sc, "ceiling_km", lambda _: {})
    keys = sorted(ev.params)
    cols = {k: np.broadcast_to(np.asarray(ev.params[k], float), (ev.n,)) for k in keys}
    out = np.empty(ev.n)
    for i in range(ev.n):
        design = {k: float(cols[k][i]) for k in keys}
        key = (tuple(design.items()), float(budget_deg), tuple(sorted(CEILING_OBJECTIVE.items())))
        if key not in cache:
            while len(cache) >= CEILING_CACHE_SIZE:
                cache.pop(next(iter(cache)))
            cache[key] = ceiling(eqs, design, ph, math.radians(budget_deg), **CEILING_OBJECTIVE).ceiling_km
        out[i] = cache[key]
    return out


def trim_angle_deg(ev, altitude_km: float = OBJECTIVE_ALTITUDE_KM, name: str = "trim_angle") -> np.ndarray:
    """The largest rod trim angle, deg, light across the rods (``ggopt solar trim``, docs/solar.md section 7).

    Parameters
    ----------
    ev : Evaluation
        N designs of a spacecraft description with a ``[physical]`` table (``ev.spacecraft``).
    altitude_km : float
        Circular orbit altitude, km.

    Returns
    -------
    ndarray, shape (N,)
        deg; NaN where no equilibrium exists (blown over).
    """
    def compute():
        eqs, p = _objective_setup(ev, name, altitude_km)
        return np.degrees(trim(eqs, p).angle)

    # once per Evaluation: an optimizer asks one evaluation for the value and for its constraint form
    return ev.once(("trim_angle_deg", float(altitude_km)), compute).copy()


def pointing_error_deg(ev, altitude_km: float = OBJECTIVE_ALTITUDE_KM, name: str = "pointing_error") -> np.ndarray:
    """Peak body attitude error over an orbit, deg (:func:`pointing_error` with its defaults, shadow on,
    beta = 0; docs/solar.md section 8); inf where the body tumbled.

    Parameters
    ----------
    ev : Evaluation
        N designs of a spacecraft description with a ``[physical]`` table.
    altitude_km : float
        Circular orbit altitude, km.
    """
    def compute():
        eqs, p = _objective_setup(ev, name, altitude_km)
        p = {**p, SHADOW_KEY: np.ones_like(p[SHADOW_KEY])}
        return np.degrees(pointing_error(eqs, p).error)

    return ev.once(("pointing_error_deg", float(altitude_km)), compute).copy()
