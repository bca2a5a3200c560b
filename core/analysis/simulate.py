"""Nonlinear attitude motion in an exact Keplerian orbit (docs/simulate.md; docs/model.md section 8).

The equations of a spacecraft come through one contract (the nonlinear
equations of the multibody derivation)::

    eqs.coordinates                       # names, hub first (phi, theta, psi), then joints
    eqs.n                                 # number of coordinates
    eqs.mass_matrix(q, params)            # (N, n, n)
    eqs.forces(gamma, q, qd, params, e)   # (N, n): M(q) q'' = forces
    eqs.jacobi(q, qd, params)             # (N,) Jacobi integral at e = 0
    eqs.linearize(params)                 # the exact Linearization about rest (e = 0)

with primes d/d(gamma), gamma the true anomaly (rad), and the orbit's exact
variation omega^2/omega_0^2 = (1 + e cos gamma)^4, (g_0/R)/omega_0^2 =
(1 + e cos gamma)^3 (docs/model.md section 8, the paper's Eqs. (11)-(13)).

This module gives two implementations of that contract that need no
multibody derivation: :class:`RigidBodyEquations` (a single rigid body, in
pitch or in three axes, hand-derived) and :class:`LinearEquations` (any
linear :class:`~ggopt.core.spacecraft.system.SecondOrderSystem` with its first-order
eccentricity forcing, docs/model.md section 3), and the simulation itself:
:func:`simulate` (a batch of designs or initial states integrated at once by
:func:`scipy.integrate.solve_ivp`), initial states, tumbling detection, the
Jacobi-integral self-check and the measured t_half, period and steady pitch.

Units: angles in rad, rates in rad per rad of orbit angle (omega_0 = 1),
inertias in m_b a^2; one orbit is 2 pi of gamma.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Protocol, Sequence

import numpy as np

from ..errors import GGoptError
from ..spacecraft.multibody import Linearization
from ..spacecraft.vectors import cross as _cross

__all__ = [
    "NonlinearEquations",
    "SimulationError",
    "RigidBodyEquations",
    "LinearEquations",
    "RestrictedEquations",
    "Linearization",
    "rigid_spacecraft",
    "rigid_params",
    "state_rhs",
    "state_jacobian",
    "rhs_and_jacobian",
    "Simulation",
    "simulate",
    "mode_state",
    "named_state",
    "Decay",
    "measure_decay",
    "steady_amplitude",
    "METHODS",
    "HUB",
    "MODELS",
    "undamped",
    "design_params",
    "group_equations",
    "Run",
    "run",
    "linear_prediction",
]

#: The integrators offered (scipy names).
METHODS = ("DOP853", "Radau")

#: Hub (body) attitude coordinates: roll, pitch, yaw (docs/model.md section 3's phi, theta, psi).
HUB = ("phi", "theta", "psi")

TWO_PI = 2.0 * np.pi


class SimulationError(GGoptError, ValueError):
    """A simulation or Floquet request is invalid (names the parameter, value and valid range)."""


class NonlinearEquations(Protocol):  # pragma: no cover - a typing contract
    """The contract of the nonlinear equations (see the module docstring)."""

    coordinates: tuple[str, ...]
    n: int

    def mass_matrix(self, q, params): ...

    def forces(self, gamma, q, qd, params, e=0.0): ...

    def jacobi(self, q, qd, params): ...

    def linearize(self, params) -> Linearization: ...


# -- params -------------------------------------------------------------------

def _n_of(params: Mapping[str, np.ndarray]) -> int:
    return len(np.atleast_1d(next(iter(params.values()), 0.0)))  # no keys: one design


def _tile(params: Mapping[str, np.ndarray], reps: int) -> dict[str, np.ndarray]:
    """Each (N,) array repeated ``reps`` times as (N * reps,): design i at rows i*reps ... ."""
    return {k: np.repeat(np.atleast_1d(np.asarray(v)), reps) for k, v in params.items()}


def _e_batch(e, n: int) -> np.ndarray:
    e = np.asarray(e, dtype=float)
    if e.ndim == 0:
        e = np.full(n, float(e))
    if e.shape != (n,):
        raise SimulationError(f"eccentricity has shape {e.shape}; valid: a scalar or shape ({n},)")
    bad = ~(np.isfinite(e) & (e >= 0) & (e < 1))
    if bad.any():
        raise SimulationError(f"eccentricity = {float(e[bad][0])!r} is out of range; valid: 0 <= e < 1")
    return e


def _orbit_factors(gamma, e):
    """k = 1 + e cos gamma, omega/omega_0 = k^2 and d(omega/omega_0)/dgamma = -2 e k sin gamma (Eq. (11))."""
    k = 1.0 + e * np.cos(gamma)
    return k, k * k, -2.0 * e * k * np.sin(gamma)


# -- a rigid body ---------------------------------------------------------------

def _dcm(phi, theta, psi):
    """Direction cosines L (N, 3, 3), orbiting-frame components to body components.

    The flight-dynamics sequence yaw psi about z, pitch theta about y, roll phi
    about x (the paper's Eq. (15)): L = R1(phi) R2(theta) R3(psi).
    """
    cf, sf, ct, st, cp, sp = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    L = np.empty(np.shape(phi) + (3, 3), dtype=np.result_type(phi, theta, psi, float))
    L[..., 0, 0] = ct * cp
    L[..., 0, 1] = ct * sp
    L[..., 0, 2] = -st
    L[..., 1, 0] = sf * st * cp - cf * sp
    L[..., 1, 1] = sf * st * sp + cf * cp
    L[..., 1, 2] = sf * ct
    L[..., 2, 0] = cf * st * cp + sf * sp
    L[..., 2, 1] = cf * st * sp - sf * cp
    L[..., 2, 2] = cf * ct
    return L


def _euler_rates(phi, theta):
    """S (N, 3, 3) with omega_rel = S (phi', theta', psi')' in body axes, and dS/dphi, dS/dtheta."""
    cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
    z, o = np.zeros_like(phi), np.ones_like(phi)
    S = np.stack([np.stack([o, z, -st], -1), np.stack([z, cf, sf * ct], -1), np.stack([z, -sf, cf * ct], -1)], -2)
    Sf = np.stack([np.stack([z, z, z], -1), np.stack([z, -sf, cf * ct], -1), np.stack([z, -cf, -sf * ct], -1)], -2)
    St = np.stack([np.stack([z, z, -ct], -1), np.stack([z, z, -sf * st], -1), np.stack([z, z, -cf * st], -1)], -2)
    return S, Sf, St


class RigidBodyEquations:
    """A single rigid body in an exact elliptic orbit: the nonlinear-equations contract.

    The body's principal axes are its x (roll), y (pitch) and z (yaw) axes,
    with principal inertias ``params["A"], params["B"], params["C"]`` (N,)
    (m_b a^2). The gravity-gradient moment 3 (g_0/R) n x (I n), n the local
    vertical in body axes, and the frame's rotation at -omega about y with the
    exact omega(gamma) of docs/model.md section 8. theta has the sense of
    docs/model.md section 3 (its first-order forcing is -2 e sin(gamma) B).

    Parameters
    ----------
    axes : {"pitch", "three-axis"}
        ``"pitch"``: the planar motion, q = (theta,); the equation is
        Beletsky's, (1 + e cos gamma) theta'' - 2 e sin(gamma) theta' +
        2 e sin(gamma) + (3/2) sigma_p sin(2 theta) = 0 with sigma_p =
        (A - C)/B, i.e. delta = -2 theta in docs/model.md section 8.
        ``"three-axis"``: q = (phi, theta, psi), Euler's equations with the
        3-2-1 Euler angles of the body relative to the orbiting frame
        (singular at theta = +-90 deg, where the body tumbles anyway).

    Notes
    -----
    Every method accepts complex arrays (complex-step differentiation).
    """

    def __init__(self, axes: str = "pitch"):
        if axes not in ("pitch", "three-axis"):
            raise SimulationError(f"axes = {axes!r} is not known; valid: pitch, three-axis")
        self.axes = axes
        self.coordinates = ("theta",) if axes == "pitch" else HUB
        self.n = len(self.coordinates)

    def __repr__(self) -> str:
        return f"RigidBodyEquations({self.axes!r})"

    def linearize(self, params) -> Linearization:
        """The exact linearization about rest: that of :func:`rigid_spacecraft` (the multibody derivation of
        the same body, an independent formulation of these hand-derived equations), of these coordinates."""
        from ..spacecraft.linear import linearize

        return linearize(rigid_spacecraft(), params).restrict(self.coordinates)

    @staticmethod
    def _inertia(params):
        return (np.asarray(params["A"], float), np.asarray(params["B"], float), np.asarray(params["C"], float))

    def mass_matrix(self, q, params):
        """M(q), shape (N, n, n): B for pitch; S^T I S for three axes (S: Euler rates to body rates)."""
        A, B, C = self._inertia(params)
        q = np.asarray(q)
        if self.axes == "pitch":
            return np.broadcast_to(B, q.shape[:1])[:, None, None] * np.ones((1, 1, 1), dtype=q.dtype)
        S, _, _ = _euler_rates(q[:, 0], q[:, 1])
        ISt = np.stack([A, B, C], -1)[:, :, None] * S  # I S
        return np.einsum("nki,nkj->nij", S, ISt)

    def forces(self, gamma, q, qd, params, e=0.0):
        """Generalized forces F with M(q) q'' = F, shape (N, n) (docs/model.md section 8).

        Parameters
        ----------
        gamma : float
            True anomaly (rad).
        q, qd : ndarray, shape (N, n)
            Angles (rad) and their rates d/dgamma.
        params : mapping
            ``A``, ``B``, ``C``, each (N,).
        e : float or ndarray (N,)
            Orbit eccentricity, 0 <= e < 1.
        """
        A, B, C = self._inertia(params)
        q, qd = np.asarray(q), np.asarray(qd)
        e = np.asarray(e, dtype=float)
        k, w, wp = _orbit_factors(gamma, e)
        if self.axes == "pitch":
            th, thd = q[:, 0], qd[:, 0]
            # B (theta_dot_dot - omega_dot) = -3 (g0/R) (A - C) sin cos, divided by omega^2 = k^4.
            out = (-B * (wp / w) * (thd - 1.0) - 1.5 * (A - C) * np.sin(2.0 * th) / k)
            return out[:, None]
        phi, th, psi = q[:, 0], q[:, 1], q[:, 2]
        I = np.stack([A, B, C], -1)
        L = _dcm(phi, th, psi)
        S, Sf, St = _euler_rates(phi, th)
        # Time derivatives in units of omega_0 = 1: d/dt = w d/dgamma.
        qdot = w[..., None] * qd if np.ndim(w) else w * qd
        wrel = np.einsum("nij,nj->ni", S, qdot)
        Wf = np.zeros_like(wrel)
        Wf[:, 1] = -w
        wdot_f = np.zeros_like(wrel)
        wdot_f[:, 1] = -w * wp  # d(-omega)/dt = -omega domega/dgamma
        LW = np.einsum("nij,nj->ni", L, Wf)
        wb = wrel + LW
        Sdot = Sf * qdot[:, 0, None, None] + St * qdot[:, 1, None, None]
        # dL/dt = -[wrel x] L, so d(L Wf)/dt = -wrel x (L Wf) + L dWf/dt
        acc_known = (np.einsum("nij,nj->ni", Sdot, qdot) - _cross(wrel, LW)
                     + np.einsum("nij,nj->ni", L, wdot_f))
        nvec = L[:, :, 2]  # the local vertical (z of the frame) in body axes
        G = 3.0 * (k ** 3)[..., None] * _cross(nvec, I * nvec) if np.ndim(k) else 3.0 * k ** 3 * _cross(nvec, I * nvec)
        rhs = G - _cross(wb, I * wb) - I * acc_known  # = I S qdot_dot
        M = self.mass_matrix(q, params)
        Fq = np.einsum("nki,nk->ni", S, rhs)  # S^T (I S qddot)
        # qddot (time) = w^2 q'' + w wp q'  ->  M q'' = (Fq - M w wp q') / w^2
        return (Fq - np.einsum("nij,nj->ni", M, qd) * (w * wp)[..., None]) / (w * w)[..., None]

    def state_jacobian(self, gamma, x, params, e=0.0):
        """Analytic Jacobian of the first-order equations, pitch only, shape (N, 2, 2).

        :func:`state_jacobian` uses it for the rigid body's pitch equations. x' = (theta', -(w'/w)(theta' - 1) - (3/2) sigma_p sin(2 theta) / k).
        """
        if self.axes != "pitch":
            raise AttributeError("state_jacobian: pitch only")
        A, B, C = self._inertia(params)
        e = np.asarray(e, dtype=float)
        k, w, wp = _orbit_factors(gamma, e)
        x = np.asarray(x)
        J = np.zeros((x.shape[0], 2, 2), dtype=x.dtype)
        J[:, 0, 1] = 1.0
        J[:, 1, 0] = -3.0 * (A - C) / B * np.cos(2.0 * x[:, 0]) / k
        J[:, 1, 1] = -wp / w
        return J

    def jacobi(self, q, qd, params):
        """Jacobi integral at e = 0 (rotating-frame energy), zero at rest at q = 0, shape (N,).

        T2 - T0 + V: (1/2) w_rel.I.w_rel - (1/2) (L W).I.(L W) + (3/2) n.I.n,
        minus its value at rest (docs/model.md section 8).
        """
        A, B, C = self._inertia(params)
        q, qd = np.asarray(q), np.asarray(qd)
        if self.axes == "pitch":
            th, thd = q[:, 0], qd[:, 0]
            return 0.5 * B * thd ** 2 + 1.5 * (A - C) * np.sin(th) ** 2
        I = np.stack([A, B, C], -1)
        L = _dcm(q[:, 0], q[:, 1], q[:, 2])
        S, _, _ = _euler_rates(q[:, 0], q[:, 1])
        wrel = np.einsum("nij,nj->ni", S, qd)
        LW = -L[:, :, 1]
        nvec = L[:, :, 2]
        J = 0.5 * np.sum(I * wrel * wrel, -1) - 0.5 * np.sum(I * LW * LW, -1) + 1.5 * np.sum(I * nvec * nvec, -1)
        return J - (-0.5 * B + 1.5 * C)


def rigid_params(A, B, C) -> dict[str, np.ndarray]:
    """Principal inertias as the (N,) params of :class:`RigidBodyEquations` (m_b a^2)."""
    A, B, C = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, float)) for x in (A, B, C)))
    return {"A": A.copy(), "B": B.copy(), "C": C.copy()}


# -- the linear system in the same contract --------------------------------------

class LinearEquations:
    """A linear system M q'' + D q' + K q = e Im(F e^{i gamma}) behind the contract.

    The equations of docs/model.md section 3 (the first-order theory in e:
    the orbit's exact variation is not in them). Several systems (the two
    groups of three-axis) are stacked block-diagonally. ``params`` is ignored
    beyond its length: the systems carry their N designs.

    Parameters
    ----------
    systems : SecondOrderSystem or sequence of them
    """

    def __init__(self, systems):
        if not isinstance(systems, (list, tuple)):
            systems = (systems,)
        self.systems = tuple(systems)
        self.coordinates = tuple(c for s in self.systems for c in s.coords)
        self.n = len(self.coordinates)
        N = self.systems[0].M.shape[0]
        self.M = np.zeros((N, self.n, self.n))
        self.D = np.zeros_like(self.M)
        self.K = np.zeros_like(self.M)
        self.F = np.zeros((N, self.n), dtype=complex)
        i = 0
        for s in self.systems:
            j = i + len(s.coords)
            self.M[:, i:j, i:j], self.D[:, i:j, i:j], self.K[:, i:j, i:j] = s.M, s.D, s.K
            if s.forcing is not None:
                self.F[:, i:j] = s.forcing
            i = j

    def _rows(self, q):
        n = np.shape(q)[0]
        N = self.M.shape[0]
        if n == N:
            return slice(None)
        return np.arange(n) // (n // N)  # a tiled batch: design i repeated

    def mass_matrix(self, q, params):
        """M, shape (N, n, n)."""
        return self.M[self._rows(q)]

    def forces(self, gamma, q, qd, params, e=0.0):
        """-D q' - K q + e Im(F e^{i gamma}), shape (N, n)."""
        r = self._rows(q)
        e = np.asarray(e, dtype=float)
        f = np.imag(self.F[r] * np.exp(1j * gamma))
        return (-np.einsum("nij,nj->ni", self.D[r], qd) - np.einsum("nij,nj->ni", self.K[r], q)
                + (e[..., None] if e.ndim else e) * f)

    def linearize(self, params) -> Linearization:
        """These equations as they are (linear): D's symmetric part the damping, its skew part G."""
        N, n = self.M.shape[0], self.n
        D = 0.5 * (self.D + np.swapaxes(self.D, 1, 2))
        return Linearization(self.coordinates, np.zeros((N, n)), self.M, D, self.D - D, self.K, self.F.real,
                             self.F.imag, np.zeros((N, n, 3)))

    def jacobi(self, q, qd, params):
        """(1/2) q'.M.q' + (1/2) q.K_sym.q (the gyroscopic part of D does no work)."""
        r = self._rows(q)
        Ks = 0.5 * (self.K[r] + np.swapaxes(self.K[r], 1, 2))
        return 0.5 * np.einsum("ni,nij,nj->n", qd, self.M[r], qd) + 0.5 * np.einsum("ni,nij,nj->n", q, Ks, q)


class RestrictedEquations:
    """Nonlinear equations with some coordinates locked at zero: the motion of one group.

    The locked coordinates are held at q = q' = q'' = 0 by constraint forces
    (which do no work), so the free coordinates obey the rows and columns of
    M and F that belong to them: M_ff q_f'' = F_f. Exact for a planar
    (longitudinal) motion, which the symmetric spacecraft's equations leave
    invariant; for the lateral group it removes the pitch motion the paper's
    lateral analysis leaves out (docs/model.md section 3: the groups separate
    when second-order terms are negligible).

    Parameters
    ----------
    eqs : NonlinearEquations
    free : sequence of str
        The coordinates kept, in the order of ``eqs.coordinates``.
    """

    def __init__(self, eqs, free: Sequence[str]):
        unknown = [c for c in free if c not in eqs.coordinates]
        if unknown:
            raise SimulationError(f"coordinate '{unknown[0]}' is not one of {', '.join(eqs.coordinates)}")
        self.base = eqs
        self.idx = np.array([i for i, c in enumerate(eqs.coordinates) if c in free])
        self.coordinates = tuple(eqs.coordinates[i] for i in self.idx)
        self.n = len(self.coordinates)

    def __getattr__(self, name):  # e.g. the base equations' spacecraft
        if name == "base":
            raise AttributeError(name)
        return getattr(self.base, name)

    def _full(self, q):
        q = np.asarray(q)
        out = np.zeros(q.shape[:1] + (self.base.n,), dtype=q.dtype)
        out[:, self.idx] = q
        return out

    def mass_matrix(self, q, params):
        """M_ff, shape (N, n_free, n_free)."""
        M = np.asarray(self.base.mass_matrix(self._full(q), params))
        return M[:, self.idx][:, :, self.idx]

    def forces(self, gamma, q, qd, params, e=0.0):
        """F_f, shape (N, n_free)."""
        return np.asarray(self.base.forces(gamma, self._full(q), self._full(qd), params, e))[:, self.idx]

    def jacobi(self, q, qd, params):
        """The base equations' Jacobi integral with the locked coordinates at zero."""
        return self.base.jacobi(self._full(q), self._full(qd), params)

    def linearize(self, params) -> Linearization:
        """The base equations' exact linearization, restricted to the free coordinates."""
        return self.base.linearize(params).restrict(self.coordinates)


# -- the first-order state equations and their Jacobian ---------------------------

def state_rhs(eqs, params, e):
    """x' = f(gamma, x) for the stacked state x = (q, q'), shape (N, 2n) -> (N, 2n).

    Multibody equations (:func:`ggopt.core.spacecraft.multibody.nonlinear_equations`, possibly
    restricted) use the compiled kernel (:mod:`ggopt.core.analysis.compiled`) when it is
    enabled; the numpy expressions below are the reference and the fallback.
    """
    from . import compiled

    if compiled.enabled():
        fc = compiled.rhs(eqs, params, e)
        if fc is not None:
            return fc
    n = eqs.n

    def f(gamma, X):
        q, qd = X[:, :n], X[:, n:]
        M = eqs.mass_matrix(q, params)
        F = eqs.forces(gamma, q, qd, params, e)
        qdd = np.linalg.solve(M, F[..., None])[..., 0]
        return np.concatenate([qd, qdd], axis=1)

    return f


def _tiled_rhs(eqs, params, e, reps):
    ep = np.asarray(e, float)
    return state_rhs(eqs, _tile(params, reps), np.repeat(ep, reps) if ep.ndim else ep)


def state_jacobian(eqs, params, e, method: str = "auto"):
    """A function J(gamma, X) -> (N, 2n, 2n), the Jacobian of :func:`state_rhs`.

    Parameters
    ----------
    method : {"auto", "complex", "central"}
        ``"complex"``: complex-step differentiation (step 1e-30 rad, exact to
        rounding; needs ``forces`` and ``mass_matrix`` to be analytic in
        complex input). ``"analytic"``: the equations' own optional
        ``state_jacobian(gamma, x, params, e)`` (RigidBodyEquations in pitch).
        ``"central"``: central differences with step
        h = 6e-6 (1 + |x|), error O(h^2) ~ 1e-10 relative. ``"auto"``
        chooses complex when a trial at a random state agrees with central
        differences to 1e-6 relative, else central.

    Returns
    -------
    jac : callable
    method : str
        The one used.
    """
    m = 2 * eqs.n
    N = _n_of(params)
    f_c = _tiled_rhs(eqs, params, e, m)
    f_2 = _tiled_rhs(eqs, params, e, 2 * m)
    eye = np.eye(m)

    def complex_step(gamma, X):
        h = 1e-30
        Xp = (X[:, None, :] + 1j * h * eye[None]).reshape(N * m, m)
        return np.swapaxes(np.imag(f_c(gamma, Xp)).reshape(N, m, m) / h, 1, 2)

    def central(gamma, X):
        h = 6e-6 * (1.0 + np.abs(X))  # (N, m): (3 eps)^(1/3), balancing O(h^2) truncation and eps/h rounding
        d = h[:, :, None] * eye[None]  # (N, m(j), m)
        Xp = np.concatenate([X[:, None, :] + d, X[:, None, :] - d], axis=1).reshape(N * 2 * m, m)
        out = f_2(gamma, Xp).reshape(N, 2, m, m)
        return np.swapaxes((out[:, 0] - out[:, 1]) / (2.0 * h[:, :, None]), 1, 2)

    if method == "central":
        return central, "central"
    if method not in ("auto", "complex", "analytic"):
        raise SimulationError(f"jacobian method = {method!r} is not known; valid: auto, analytic, complex, central")
    if method in ("auto", "analytic") and isinstance(eqs, RigidBodyEquations) and eqs.axes == "pitch":
        return (lambda gamma, X: eqs.state_jacobian(gamma, X, params, e)), "analytic"
    if method in ("auto", "complex"):
        from . import compiled

        fjc = compiled.jacobian(eqs, params, e) if compiled.enabled() else None
        if fjc is not None:  # the compiled kernel's complex step
            return (lambda gamma, X: fjc(gamma, X)[1]), "complex"
    if method == "complex":
        return complex_step, "complex"
    rng = np.random.default_rng(0)
    X = 0.1 * rng.standard_normal((N, m))
    try:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("error", np.exceptions.ComplexWarning)
            Jc = complex_step(0.7, X)
        ok = np.all(np.isfinite(Jc))
        if ok:
            Jd = central(0.7, X)
            ok = np.max(np.abs(Jc - Jd)) <= 1e-6 * (1.0 + np.max(np.abs(Jd)))
    except (TypeError, ValueError, np.exceptions.ComplexWarning):
        ok = False
    return (complex_step, "complex") if ok else (central, "central")


def rhs_and_jacobian(eqs, params, e, method: str = "auto"):
    """A function (gamma, X) -> (f, J): :func:`state_rhs` and :func:`state_jacobian` in one batched call.

    For the complex step, f is the real part of the perturbed evaluations
    (exact to O(h^2) = 1e-60); for central differences the unperturbed rows
    ride along in the same call. One call of the equations per evaluation,
    which is what costs when the equations' per-call overhead dominates.

    Returns
    -------
    fj : callable
    method : str
        ``"analytic"``, ``"complex"`` or ``"central"``.
    """
    from . import compiled

    if method in ("auto", "complex") and compiled.enabled():
        fjc = compiled.jacobian(eqs, params, e)
        if fjc is not None:
            return fjc, "complex"
    jac, used = state_jacobian(eqs, params, e, method)
    m = 2 * eqs.n
    N = _n_of(params)
    eye = np.eye(m)
    if used == "analytic":
        f = state_rhs(eqs, params, e)
        return (lambda g, X: (f(g, X), jac(g, X))), used
    if used == "complex":
        f_c = _tiled_rhs(eqs, params, e, m)

        def fj(g, X):
            h = 1e-30
            out = f_c(g, (X[:, None, :] + 1j * h * eye[None]).reshape(N * m, m)).reshape(N, m, m)
            return np.real(out[:, 0]), np.swapaxes(np.imag(out) / h, 1, 2)

        return fj, used
    f_3 = _tiled_rhs(eqs, params, e, 2 * m + 1)

    def fj(g, X):
        hh = 6e-6 * (1.0 + np.abs(X))
        d = hh[:, :, None] * eye[None]
        Xp = np.concatenate([X[:, None, :], X[:, None, :] + d, X[:, None, :] - d], axis=1).reshape(-1, m)
        out = f_3(g, Xp).reshape(N, 2 * m + 1, m)
        return out[:, 0], np.swapaxes((out[:, 1:m + 1] - out[:, m + 1:]) / (2.0 * hh[:, :, None]), 1, 2)

    return fj, used


# -- linearization -------------------------------------------------------------
# One Linearization type: the exact one of ggopt.core.spacecraft.multibody (M, D, G, K and the
# e-forcing; its modes, forced response and restriction to a group). The equations simulated here
# are linearized exactly by their own ``linearize(params)`` (the contract, module docstring); a
# finite-difference linearization of any equations is a test oracle only (tests/oracles.py).

# -- initial states ------------------------------------------------------------------

def mode_state(lin: Linearization, k: int, amplitude: float, coordinate: str | None = None) -> np.ndarray:
    """The state x0 = (q, q') of the k-th linear mode (0 = least damped) at an amplitude.

    Of a complex pair, the member with Im s >= 0; x0 = Re(c v) scaled so that
    the largest angle (or ``coordinate``'s) is ``amplitude`` rad at gamma = 0.

    Parameters
    ----------
    lin : Linearization
    k : int
        Mode index, least damped first, one per conjugate pair.
    amplitude : float
        rad.

    Returns
    -------
    ndarray, shape (N, 2n)
    """
    n = len(lin.coordinates)
    picks = _pair_index(lin.eigenvalues)
    if not 0 <= k < picks.shape[1]:
        raise SimulationError(f"mode = {k + 1} is out of range; valid: 1 to {picks.shape[1]}")
    j = picks[:, k]
    v = np.take_along_axis(lin.right, j[:, None, None], 2)[:, :, 0]  # (N, 2n)
    if coordinate is not None:
        c = lin.coordinates.index(coordinate)
    else:
        c = np.argmax(np.abs(v[:, :n]), axis=1)
    vc = v[np.arange(v.shape[0]), c]
    v = v * (np.conj(vc) / np.abs(vc))[:, None]  # that coordinate real and positive at gamma = 0
    v = v / np.max(np.abs(v[:, :n].real), axis=1, keepdims=True) if coordinate is None else v / np.abs(vc)[:, None]
    return amplitude * np.real(v)


def _pair_index(s: np.ndarray) -> np.ndarray:
    """Column indices of one member (Im >= 0) of each conjugate pair, least damped first, (N, n_modes)."""
    rows = [[j for j in range(len(si)) if si[j].imag >= -1e-12 * max(1.0, abs(si[j]))] for si in s]
    m = min(len(r) for r in rows)
    return np.array([r[:m] for r in rows])


def named_state(coordinates: Sequence[str], values: Mapping[str, float], n_designs: int = 1) -> np.ndarray:
    """A state from named angles and rates: ``{"theta": 0.17, "theta'": 0.0}`` (rad, rad/rad).

    A rate is named with a trailing prime or ``_rate``. Unnamed entries are zero.

    Raises
    ------
    SimulationError
        For a name that is not a coordinate (or its rate).
    """
    n = len(coordinates)
    x = np.zeros((n_designs, 2 * n))
    for name, val in values.items():
        base, rate = name, False
        for suf in ("'", "_rate", "_dot"):
            if name.endswith(suf):
                base, rate = name[: -len(suf)], True
        if base not in coordinates:
            from ..spacecraft.params import suggest

            raise SimulationError(f"initial coordinate '{name}'{suggest(base, coordinates)} is not known; "
                                  f"valid: {', '.join(coordinates)} (a rate with a trailing ')")
        x[:, coordinates.index(base) + (n if rate else 0)] = float(val)
    return x


# -- simulation -------------------------------------------------------------------

@dataclass
class Simulation:
    """A batch of N simulated motions, sampled on one grid of true anomaly.

    Attributes
    ----------
    coordinates : tuple of str
    gamma : ndarray, shape (T,)
        True anomaly, rad (orbits = gamma / 2 pi).
    x : ndarray, shape (N, T, 2n)
        States (q, q') at the samples; NaN after a design tumbled.
    e : ndarray, shape (N,)
    tumbled : ndarray of bool, shape (N,)
    tumble_orbit : ndarray, shape (N,)
        Orbits at which an angle first reached the tumbling limit; NaN if never.
    jacobi : ndarray, shape (N, T) or None
        The Jacobi integral minus its value at rest, at e = 0 (None for e > 0).
    jacobi_drift : ndarray, shape (N,) or None
        max |J - J0| / |J0| over the run at e = 0, J measured from rest (None for e > 0).
    nfev : int
        Right-hand-side evaluations of the batched system.
    method, rtol, atol
        The integrator settings.
    """

    coordinates: tuple[str, ...]
    gamma: np.ndarray
    x: np.ndarray
    e: np.ndarray
    tumbled: np.ndarray
    tumble_orbit: np.ndarray
    jacobi: np.ndarray | None
    jacobi_drift: np.ndarray | None
    nfev: int
    method: str
    rtol: float
    atol: float
    tumble_deg: float = 85.0

    @property
    def orbits(self) -> np.ndarray:
        """Sample times in orbits, shape (T,)."""
        return self.gamma / TWO_PI

    def q(self, name: str) -> np.ndarray:
        """Coordinate ``name`` (rad), shape (N, T)."""
        return self.x[:, :, self.coordinates.index(name)]

    def rate(self, name: str) -> np.ndarray:
        """d(name)/dgamma (rad/rad), shape (N, T)."""
        return self.x[:, :, len(self.coordinates) + self.coordinates.index(name)]


def _check_run(orbits, method, rtol):
    if not (isinstance(orbits, (int, float, np.floating, np.integer)) and np.isfinite(orbits) and orbits > 0):
        raise SimulationError(f"orbits = {orbits!r} is out of range; valid: a finite number > 0")
    if method not in METHODS:
        raise SimulationError(f"method = {method!r} is not known; valid: {', '.join(METHODS)}")
    if not (np.isfinite(rtol) and 1e-14 <= rtol <= 1e-2):
        raise SimulationError(f"rtol = {rtol!r} is out of range; valid: 1e-14 to 1e-2")


def _initial_state(x0, N: int, n: int) -> np.ndarray:
    """The initial states of N designs, validated: one row is repeated for every design.

    Parameters
    ----------
    x0 : ndarray, shape (N, 2n) or (2n,)
        Initial (q, q'): rad and rad per rad of true anomaly.
    N : int
        Designs.
    n : int
        Coordinates.

    Returns
    -------
    ndarray, shape (N, 2n)

    Raises
    ------
    SimulationError
        A wrong shape or a state that is not finite.
    """
    x0 = np.atleast_2d(np.asarray(x0, dtype=float))
    if x0.shape[0] == 1 and N > 1:
        x0 = np.repeat(x0, N, axis=0)
    if x0.shape != (N, 2 * n):
        raise SimulationError(f"initial state has shape {x0.shape}; valid: ({N}, {2 * n})")
    if not np.isfinite(x0).all():
        raise SimulationError("initial state is not finite; valid: finite angles and rates")
    return x0


def _solve_segment(eqs, params, e, alive, x_start, g_start, t_eval, *, hub, lim, method, rtol, atol, scale,
                   progress, span):
    """One stacked solve_ivp run of the designs still alive, stopped at the first tumble.

    Parameters
    ----------
    eqs : NonlinearEquations
    params : mapping of str to ndarray (N,)
    e : ndarray, shape (N,)
    alive : ndarray of int
        The designs integrated (not tumbled).
    x_start : ndarray, shape (alive.size, 2n)
        Their states at ``g_start`` (rad, rad/rad).
    g_start : float
        True anomaly at the start of the segment, rad.
    t_eval : ndarray
        The samples from the next one to the end of the run, rad.
    hub : list of int
        The angles watched for a tumble (every angle).
    lim : float or ndarray (n,)
        The tumbling limit, rad.
    method, rtol, atol
        As :func:`simulate`.
    scale : float
        1 / sqrt(N): the tolerances' share of the batch's RMS error norm.
    progress : callable or None
        As :func:`simulate`, called every 50 right-hand-side evaluations.
    span : tuple of float
        The whole run's (gamma0, gamma_end), rad, for the fraction done.

    Returns
    -------
    OdeResult
        solve_ivp's result (status 1 at a tumble).

    Raises
    ------
    SimulationError
        The integration failed.
    """
    sub = {k: np.atleast_1d(np.asarray(v))[alive] for k, v in params.items()}
    f = state_rhs(eqs, sub, e[alive])
    m, n2 = alive.size, x_start.shape[1]
    gamma0, g_end = span
    calls = [0]

    def rhs(g, y):
        calls[0] += 1
        if progress is not None and calls[0] % 50 == 0:
            progress(min(1.0, (g - gamma0) / (g_end - gamma0)))
        return f(g, y.reshape(m, n2)).ravel()

    def event(g, y):
        if not hub:
            return 1.0
        return np.min(lim - np.abs(y.reshape(m, n2)[:, hub]))

    event.terminal = True
    event.direction = -1
    from scipy.integrate import solve_ivp  # here: scipy.integrate costs every ggopt process ~0.3 s to import

    sol = solve_ivp(rhs, (g_start, g_end), x_start.ravel(), method=method, t_eval=t_eval,
                    rtol=rtol * scale, atol=atol * scale, events=event if hub else None)
    if sol.status == -1:
        raise SimulationError(f"the integration failed at orbit {sol.t[-1] / TWO_PI if sol.t.size else 0:.4g}: "
                              f"{sol.message}; valid: a smaller --rtol, --method Radau or a smaller amplitude")
    return sol


def _tumbled_at_event(sol, n2: int, hub, lim):
    """Which designs of a segment stopped by the tumble event reached the limit.

    Parameters
    ----------
    sol : OdeResult
        A segment (:func:`_solve_segment`) that ended on its event.
    n2 : int
        State size, 2n.
    hub : list of int
        The angles watched.
    lim : float or ndarray (n,)
        The tumbling limit, rad.

    Returns
    -------
    g_event : float
        True anomaly of the event, rad.
    y_event : ndarray, shape (m, 2n)
        The segment's states there.
    over : ndarray of bool, shape (m,)
        The designs at the limit (at least one: the nearest, when rounding hides it).
    """
    ge = sol.t_events[0][0]
    ye = sol.y_events[0][0].reshape(-1, n2)
    over = np.any(np.abs(ye[:, hub]) >= lim * (1 - 1e-9), axis=1)
    if not over.any():
        over[np.argmax(np.max(np.abs(ye[:, hub]) / lim, axis=1))] = True
    return ge, ye, over


def _integrate(eqs, params, x0, e, gamma, *, lim, method, rtol, atol, progress, threads=None):
    """The sampled motions of N designs, each stopped at its tumble (NaN after).

    The designs are integrated as one stacked state; at a tumble the run
    restarts from the event with the survivors, on the same sample grid.

    Parameters
    ----------
    eqs : NonlinearEquations
    params : mapping of str to ndarray (N,)
    x0 : ndarray, shape (N, 2n)
        Initial states at ``gamma[0]`` (rad, rad/rad).
    e : ndarray, shape (N,)
    gamma : ndarray, shape (T,)
        The samples' true anomalies, rad.
    lim : float or ndarray (n,)
        The tumbling limit, rad.
    method, rtol, atol, progress, threads
        As :func:`simulate`.

    Returns
    -------
    X : ndarray, shape (N, T, 2n)
    tumbled : ndarray of bool, shape (N,)
    tumble_orbit : ndarray, shape (N,)
        Orbits from ``gamma[0]`` to the tumble; NaN if never.
    nfev : int
    """
    if method == "DOP853":
        from . import compiled

        if compiled.enabled():
            out = _integrate_compiled(eqs, params, x0, e, gamma, lim=lim, rtol=rtol, atol=atol, progress=progress,
                                      threads=threads)
            if out is not None:
                return out
    N, n2 = x0.shape
    T = gamma.size
    hub = list(range(eqs.n))  # every angle: the hub's attitude and each joint's (a rod falling over)
    X = np.full((N, T, n2), np.nan)
    X[:, 0] = x0
    tumbled = np.zeros(N, dtype=bool)
    t_orbit = np.full(N, np.nan)
    if hub:  # a start outside the +-tumble_deg range has tumbled at once (a result)
        out0 = np.any(np.abs(x0[:, hub]) >= lim, axis=1)
        tumbled[out0], t_orbit[out0] = True, 0.0
        X[out0, 1:] = np.nan
    alive = np.flatnonzero(~tumbled)
    g_start, x_start, i_start = gamma[0], x0[alive], 0
    nfev = 0
    scale = 1.0 / np.sqrt(N)
    while alive.size and i_start < T - 1:
        sol = _solve_segment(eqs, params, e, alive, x_start, g_start, gamma[i_start:], hub=hub, lim=lim,
                             method=method, rtol=rtol, atol=atol, scale=scale, progress=progress,
                             span=(gamma[0], gamma[-1]))
        nfev += sol.nfev
        k = sol.t.size
        X[alive, i_start:i_start + k] = sol.y.reshape(alive.size, n2, k).transpose(0, 2, 1)
        if not (sol.status == 1 and sol.t_events[0].size):
            break
        ge, ye, over = _tumbled_at_event(sol, n2, hub, lim)
        tumbled[alive[over]] = True
        t_orbit[alive[over]] = (ge - gamma[0]) / TWO_PI
        i_start += k
        if i_start >= T:
            break
        # restart on the grid: integrate the survivors from the event (the next t_eval starts after it)
        x_start, g_start, alive = ye[~over], ge, alive[~over]
    return X, tumbled, t_orbit, nfev


#: Designs per thread at least: the lanes kernel's cost per design side by side is about 1.3x at 34
#: designs and 2.6x at 8 what it is at 100 (docs/performance.md), so a second thread pays from about 2 x 32.
THREAD_MIN_DESIGNS = 32


def batch_threads(threads, n_designs: int) -> int:
    """The threads a batch of ``n_designs`` is integrated in: ``threads`` if given, else automatic.

    Automatic (None): the CPUs this process may use (``os.sched_getaffinity``), at most one per
    :data:`THREAD_MIN_DESIGNS` designs; 1 outside the main thread, where a pool or a Dask worker
    already runs tasks side by side. The numbers do not depend on it (each design is integrated alone).
    """
    if threads is not None:
        return int(threads)
    import threading

    from .modal import default_threads

    if threading.current_thread() is not threading.main_thread():
        return 1
    return max(1, min(default_threads(), n_designs // THREAD_MIN_DESIGNS))


def _integrate_compiled(eqs, params, x0, e, gamma, *, lim, rtol, atol, progress, threads=None):
    """:func:`_integrate` by the compiled DOP853 (:func:`ggopt.core.analysis.compiled.integrate`).

    Each design has its own step control at ``rtol`` and ``atol`` (as if
    integrated alone) and stops at its own tumble; designs without radiation
    go side by side through the lanes kernel (:mod:`ggopt.core.analysis.lanes`).
    None when the equations have no compiled kernel.
    """
    from . import compiled

    N, n2 = x0.shape
    n = n2 // 2
    limv = np.broadcast_to(np.asarray(lim, float), (n,))
    X = np.full((N, gamma.size, n2), np.nan)
    X[:, 0] = x0
    tumbled = np.any(np.abs(x0[:, :n]) >= limv, axis=1)  # a start beyond the limit has tumbled at once
    t_orbit = np.where(tumbled, 0.0, np.nan)
    alive = np.flatnonzero(~tumbled)
    nfev = 0
    # up to 20 progress reports, in near-equal chunks of at least 128 designs side by side (compiled.integrate's
    # lanes: per design, 100 side by side cost about 60 % of 34 and 40 % of 8)
    done = 0
    for idx in np.array_split(alive, max(1, min(20, alive.size // 128))):
        if not idx.size:
            continue
        sub = {k: np.atleast_1d(np.asarray(v))[idx] for k, v in params.items()}
        r = compiled.integrate(eqs, sub, x0[idx], e[idx], gamma, rtol=rtol, atol=atol, lim=limv, lanes=True,
                               threads=batch_threads(threads, idx.size))
        if r is None:
            return None
        Y, status, _, ev, nf = r
        if (status < 0).any():
            raise SimulationError("the integration failed: the step size fell below the spacing of floating-point "
                                  "numbers; valid: a smaller --rtol, --method Radau or a smaller amplitude")
        X[idx] = Y
        hit = status == 1
        tumbled[idx[hit]] = True
        t_orbit[idx[hit]] = (ev[hit, 0] - gamma[0]) / TWO_PI
        nfev += int(nf.sum())
        done += idx.size
        if progress is not None:
            progress(min(1.0, done / alive.size))
    return X, tumbled, t_orbit, nfev


def _jacobi_record(eqs, params, X):
    """The Jacobi integral along N motions at e = 0, measured from rest, and its drift.

    Parameters
    ----------
    eqs : NonlinearEquations
    params : mapping of str to ndarray (N,)
    X : ndarray, shape (N, T, 2n)
        The sampled states (NaN after a tumble).

    Returns
    -------
    jacobi : ndarray, shape (N, T)
        J - J(rest): the motion's own energy, the scale of the drift; NaN where the state is.
    drift : ndarray, shape (N,)
        max |J - J0| / |J0| over the run.
    """
    N, T = X.shape[:2]
    n = eqs.n
    q, qd = X[:, :, :n].reshape(-1, n), X[:, :, n:].reshape(-1, n)
    ok = np.isfinite(q).all(axis=1) & np.isfinite(qd).all(axis=1)
    # _tile repeats each design T times: its rows match the (N, T) flattening
    Jall = np.asarray(eqs.jacobi(np.where(ok[:, None], q, 0.0), np.where(ok[:, None], qd, 0.0),
                                 _tile(params, T)), float)
    jac = np.where(ok, Jall, np.nan).reshape(N, T)
    J0 = jac[:, :1]
    rest = np.asarray(eqs.jacobi(np.zeros((N, n)), np.zeros((N, n)), params), float)
    jac = jac - rest[:, None]  # J - J(rest): the motion's own energy, the scale of the drift
    J0 = J0 - rest[:, None]
    ref = np.maximum(np.abs(J0[:, 0]), 1e-300)
    drift = np.nanmax(np.abs(jac - J0), axis=1) / ref
    return jac, drift


def simulate(
    eqs,
    params: Mapping[str, np.ndarray],
    x0: np.ndarray,
    orbits: float,
    e=0.0,
    *,
    method: str = "DOP853",
    rtol: float = 1e-10,
    atol: float | None = None,
    samples_per_orbit: int = 200,
    tumble_deg: float = 85.0,
    gamma0: float = 0.0,
    progress=None,
    threads: int | None = None,
) -> Simulation:
    """Integrate N motions at once: one stacked state, one vectorized right-hand side.

    Parameters
    ----------
    eqs : NonlinearEquations
    params : mapping of str to ndarray (N,)
        What ``eqs`` takes (for :class:`RigidBodyEquations`, ``A``, ``B``, ``C``).
    x0 : ndarray, shape (N, 2n) or (2n,)
        Initial (q, q') at ``gamma0``: rad and rad per rad of true anomaly.
    orbits : float
        Length of the run, orbits (> 0).
    e : float or ndarray (N,)
        Eccentricity, 0 <= e < 1 (exact orbit, docs/model.md section 8).
    method : {"DOP853", "Radau"}
        solve_ivp's integrator; Radau for stiff dampers.
    rtol : float
        Relative tolerance. The batch's error norm is an RMS over every
        component, so rtol and atol are divided by sqrt(N): each design is
        integrated at least as accurately as alone.
    atol : float, optional
        Absolute tolerance, default ``rtol * 1e-3`` (rad).
    samples_per_orbit : int
    tumble_deg : float or array_like, shape (n,)
        Any angle (the hub's phi, theta, psi or a joint's) reaching this many
        degrees is a tumble: the body leaves the gravity-gradient well or a
        rod falls over. 85 by default, short of the 3-2-1 angles' singularity
        at theta = 90 deg, where the mass matrix becomes singular and the
        integration would stall. A result, recorded with its time; that design stops
        there (NaN after). An array gives each coordinate its own limit (e.g. a
        pointing budget on the hub's angles only, docs/solar.md section 8).
    gamma0 : float
        True anomaly at the start, rad.
    progress : callable, optional
        Called now and then with the fraction of the run done (0 to 1).
    threads : int, optional
        Compiled path, designs without radiation: the designs of a batch in this many groups, integrated
        at once in as many threads (the same numbers bit for bit; 1: one core). Default: the CPUs this
        process may use, one per 32 designs at most, and 1 when called outside the main thread (a
        thread pool or a Dask worker, which already runs tasks side by side); :func:`batch_threads`.

    Returns
    -------
    Simulation
    """
    _check_run(orbits, method, rtol)
    if threads is not None and not (isinstance(threads, (int, np.integer)) and not isinstance(threads, bool)
                                    and threads >= 1):
        raise SimulationError(f"threads={threads!r}: valid: an integer >= 1, or None (automatic)")
    N = _n_of(params)
    x0 = _initial_state(x0, N, eqs.n)
    e = _e_batch(e, N)
    atol = rtol * 1e-3 if atol is None else atol
    T = max(2, int(np.ceil(orbits * samples_per_orbit)) + 1)
    gamma = gamma0 + np.linspace(0.0, orbits * TWO_PI, T)
    X, tumbled, t_orbit, nfev = _integrate(eqs, params, x0, e, gamma, lim=np.radians(tumble_deg), method=method,
                                           rtol=rtol, atol=atol, progress=progress,
                                           threads=None if threads is None else int(threads))
    jac, drift = _jacobi_record(eqs, params, X) if np.all(e == 0.0) else (None, None)
    return Simulation(tuple(eqs.coordinates), gamma, X, e, tumbled, t_orbit, jac, drift, nfev, method, rtol, atol,
                      tumble_deg)


# -- measurements ------------------------------------------------------------------

@dataclass(frozen=True)
class Decay:
    """A measured free decay, per design (N,).

    Attributes
    ----------
    t_half : ndarray
        Orbits to half amplitude, ln 2 / (2 pi sigma) with sigma from a
        least-squares line through log|z(gamma)|, z the projection of the
        state on the least-damped linear mode; inf when it does not decay.
    period : ndarray
        Orbits, 1 / (phase rate of z per rad); inf for an aperiodic mode.
    sigma : ndarray
        Fitted decay rate per rad of orbit angle.
    envelope : ndarray, shape (N, T)
        |z| times the mode's largest angle amplitude: the decay envelope of that angle, rad.
    mode : ndarray of int, shape (N,)
        The column of :attr:`Linearization.eigenvalues` projected on.
    """

    t_half: np.ndarray
    period: np.ndarray
    sigma: np.ndarray
    envelope: np.ndarray
    mode: np.ndarray


def measure_decay(sim: Simulation, lin: Linearization, floor: float = 1e-6, ceiling: float = 10.0) -> Decay:
    """Measure t_half and period by projecting the motion on the least-damped linear mode it excites.

    z(gamma) = w . x(gamma), w the mode's left eigenvector; for the linear
    system z = z0 exp(s gamma) exactly, so the fit returns Re s and Im s.
    Samples where |z| fell below ``floor`` |z0| are left out (integration
    noise); for a growing mode the fit stops where |z| passes ``ceiling``
    |z0| (the motion leaves the small-amplitude range) or the design tumbled.

    Parameters
    ----------
    sim : Simulation
    lin : Linearization
        Of the simulated equations (``eqs.linearize(params)``).
    floor, ceiling : float
        The range of |z| / |z0| fitted.
    """
    # the least-damped mode the start excites: |z_j(0)| at least 1e-3 of the largest modal coordinate
    pairs = _pair_index(lin.eigenvalues)
    c0 = np.abs(np.einsum("nij,nj->ni", lin.left, np.nan_to_num(sim.x[:, 0])))
    c0p = np.take_along_axis(c0, pairs, 1)
    first = np.argmax(c0p >= 1e-3 * np.max(c0, axis=1, keepdims=True), axis=1)
    picks = pairs[np.arange(pairs.shape[0]), first]
    w = np.take_along_axis(lin.left, picks[:, None, None], 1)[:, 0, :]  # (N, 2n)
    v = np.take_along_axis(lin.right, picks[:, None, None], 2)[:, :, 0]
    n = len(lin.coordinates)
    z = np.einsum("nk,ntk->nt", w, sim.x)
    N = z.shape[0]
    th, per, sig = np.full(N, np.inf), np.full(N, np.inf), np.zeros(N)
    for i in range(N):
        zi = z[i]
        good = (np.isfinite(zi) & (np.abs(zi) > floor * np.abs(zi[0])) & (np.abs(zi) > 0)
                & (np.abs(zi) < ceiling * np.abs(zi[0])))
        if good.sum() < 3:
            continue
        cut = np.argmin(good) if not good.all() else good.size  # the first run only
        g, zz = sim.gamma[:cut], zi[:cut]
        if g.size < 3:
            continue
        slope = np.polyfit(g - g[0], np.log(np.abs(zz)), 1)[0]
        sig[i] = -slope
        # no measurable decay: |z| changed by less than 1e-5 (relative) over the fitted span
        th[i] = np.log(2.0) / (TWO_PI * sig[i]) if sig[i] * (g[-1] - g[0]) > 1e-5 else np.inf
        if abs(lin.eigenvalues[i, picks[i]].imag) > 1e-12:
            ph = np.unwrap(np.angle(zz))
            rate = np.polyfit(g - g[0], ph, 1)[0]
            per[i] = 1.0 / abs(rate) if rate else np.inf
    amp = 2.0 * np.max(np.abs(v[:, :n]), axis=1)  # x = 2 Re(v z) for a pair
    return Decay(th, per, sig, np.abs(z) * amp[:, None], picks)


def steady_amplitude(sim: Simulation, coordinate: str = "theta", last_orbits: float = 1.0) -> np.ndarray:
    """Half the peak-to-peak excursion of a coordinate over the last orbits of a run, rad, (N,)."""
    sel = sim.gamma >= sim.gamma[-1] - last_orbits * TWO_PI * (1 - 1e-12)
    y = sim.q(coordinate)[:, sel]
    return 0.5 * (np.max(y, axis=1) - np.min(y, axis=1))


#: The equations a group can be simulated with.
MODELS = ("nonlinear", "rigid", "linear")


def undamped(spacecraft):
    """The same description with every joint damper removed (for the Jacobi self-check).

    Parameters
    ----------
    spacecraft : ggopt.core.spacecraft.description.Spacecraft
    """
    from dataclasses import replace

    return replace(spacecraft, bodies=tuple(replace(b, damping=tuple(0.0 for _ in b.damping))
                                            for b in spacecraft.bodies))


def design_params(design: Mapping[str, object], spacecraft) -> dict[str, np.ndarray]:
    """Validated (N,) arrays of a design of a spacecraft description (its own keys).

    Parameters
    ----------
    design : mapping of str to float or (N,) array
    spacecraft : Spacecraft
        A description (docs/spacecraft.md); the paper's is configs/presets/*.toml.
    """
    from ..spacecraft.linear import design_batch

    return design_batch(spacecraft, design)[0]


def group_equations(group: str, params: Mapping[str, np.ndarray], model: str = "nonlinear", *,
                    spacecraft, damped: bool = True):
    """The equations that simulate a group of a spacecraft, and their params.

    Parameters
    ----------
    group : {"longitudinal", "lateral", "three-axis"}
    params : mapping of str to ndarray (N,)
        Validated design keys (:func:`design_params`).
    model : {"nonlinear", "rigid", "linear"}
        ``"nonlinear"``: the multibody equations of the whole spacecraft
        (:func:`ggopt.core.spacecraft.multibody.nonlinear_equations`), restricted to the
        group's coordinates (:class:`RestrictedEquations`); ``"rigid"``: the
        spacecraft with its hinges locked, one rigid body with the total
        inertias A, B, C about its mass centre (docs/model.md section 3's rigid
        limit; pitch only for longitudinal); ``"linear"``: the group's linear
        equations (:class:`LinearEquations`).
    spacecraft : Spacecraft
        The description (docs/spacecraft.md).
    damped : bool
        False removes every damper (the self-check).

    Returns
    -------
    eqs : NonlinearEquations
    eq_params : dict of str to ndarray (N,)
    """
    from ..spacecraft.linear import systems as general_systems

    if model not in MODELS:
        raise SimulationError(f"model = {model!r} is not known; valid: {', '.join(MODELS)}")
    sc = spacecraft if damped else undamped(spacecraft)
    if model == "linear":
        return LinearEquations(general_systems(sc, group, params)), dict(params)
    if model == "rigid":
        from ..spacecraft.linear import linearize as exact_linearize

        I = exact_linearize(spacecraft, params).M[:, :3, :3]  # the hub's rows: the whole, locked, about its mass centre
        off = np.abs(I - np.einsum("nii->ni", I)[:, :, None] * np.eye(3)).max()
        if off > 1e-12 * np.abs(I).max():
            raise SimulationError(f"model = 'rigid': {spacecraft.name} locked is not a body with its principal axes "
                                  "along the orbit frame's (its inertia has products); valid: nonlinear, linear")
        eqs = RigidBodyEquations("pitch" if group == "longitudinal" else "three-axis")
        if group == "lateral":
            eqs = RestrictedEquations(eqs, ("phi", "psi"))
        return eqs, rigid_params(I[:, 0, 0], I[:, 1, 1], I[:, 2, 2])
    from ..spacecraft.multibody import nonlinear_equations

    coords = tuple(c for s_ in general_systems(spacecraft, group, params) for c in s_.coords)
    eqs = nonlinear_equations(sc)
    if tuple(coords) != tuple(eqs.coordinates):
        eqs = RestrictedEquations(eqs, coords)
    return eqs, dict(params)


def rigid_spacecraft():
    """The description of one rigid body with principal inertias A, B, C (m_b a^2) along the frame's axes.

    The spacecraft of :class:`RigidBodyEquations` (its exact linearization is that of the rigid limit,
    docs/model.md section 3), with the keys of :func:`rigid_params`.
    """
    from ..spacecraft.description import Body, Parameter, Part, Spacecraft

    global _RIGID
    if _RIGID is None:
        keys = {k: Parameter(k, 1.0, 0.0, np.inf, f"principal inertia about {ax}, m_b a^2", lo_open=True)
                for k, ax in zip("ABC", "xyz")}
        hub = Body("body", None, parts=(Part("solid", (0.0, 0.0, 0.0), mass=1.0,
                                             inertia=tuple(("name", k) for k in "ABC")),))
        _RIGID = Spacecraft("rigid body", "one rigid body, principal inertias A, B, C", keys, (hub,))
    return _RIGID


_RIGID = None


# -- one design, end to end ------------------------------------------------------------

@dataclass
class Run:
    """One design simulated, measured and set beside the linear predictions (docs/simulate.md).

    Attributes
    ----------
    group, model : str
    e : float
    sim : Simulation
    lin : Linearization
        Of the simulated equations about rest (e = 0).
    x0 : ndarray (2n,)
        The initial state, rad and rad/rad.
    linear_x : ndarray (T, 2n)
        The linear prediction from the same state: the free motion of
        ``lin`` plus, for e > 0, its first-order forced response.
    decay : Decay or None
        Measured at e = 0 only (a free decay).
    measured, linear : dict of str to float
        ``t_half_orbits``, ``period_orbits`` and, with pitch and e > 0,
        ``pitch_amplitude_deg`` (over the last orbit) and ``pitch_over_e``
        (rad per unit e); the linear values from :func:`ggopt.core.evaluate`.
    check : dict
        The self-check: the Jacobi integral's drift over one orbit of the same
        start with the dampers removed at e = 0 (``jacobi_drift``), and in
        this run its largest rise relative to J0 (``jacobi_max_rise``, e = 0 only).
    """

    group: str
    model: str
    e: float
    sim: Simulation
    lin: Linearization
    x0: np.ndarray
    linear_x: np.ndarray
    decay: Decay | None
    measured: dict
    linear: dict
    check: dict


def linear_prediction(lin: Linearization, x0: np.ndarray, gamma: np.ndarray, e: float = 0.0) -> np.ndarray:
    """The linear system's motion from x0: V exp(s gamma) W (x0 - xf(0)) + xf(gamma), shape (N, T, 2n).

    xf is the first-order forced response, q = e Im(Q e^{i gamma}) (docs/model.md section 3).
    """
    Q = lin.forced() if e else np.zeros(lin.F.shape, complex)
    g = np.asarray(gamma) - gamma[0]

    def xf(gg):
        z = e * Q[:, None, :] * np.exp(1j * gg)[None, :, None]
        return np.concatenate([np.imag(z), np.real(z)], axis=2)  # (N, T, 2n)

    free0 = np.atleast_2d(x0) - xf(np.array([gamma[0]]))[:, 0]
    c = np.einsum("nij,nj->ni", lin.left, free0)
    z = c[:, None, :] * np.exp(lin.eigenvalues[:, None, :] * g[None, :, None])
    out = np.real(np.einsum("nij,ntj->nti", lin.right, z)) + xf(np.asarray(gamma))
    return out


def run(group: str, params: Mapping[str, np.ndarray], *, orbits: float = 5.0, e: float = 0.0,
        model: str = "nonlinear", mode: int | None = None, amplitude: float | None = None,
        initial: Mapping[str, float] | None = None, steady: bool = False, method: str = "DOP853",
        rtol: float = 1e-10, samples_per_orbit: int = 200, spacecraft, progress=None) -> Run:
    """Simulate one design of a group from a chosen initial state; measure; compare with the linear theory.

    Parameters
    ----------
    group : str
    params : mapping of str to ndarray (1,)
        One validated design (:func:`design_params`).
    orbits : float
    e : float
        0 <= e < 1.
    model : {"nonlinear", "rigid", "linear"}
        See :func:`group_equations`.
    mode : int, optional
        Start on this linear mode (0 = least damped) at ``amplitude`` rad.
    amplitude : float, optional
        rad, default 1 deg.
    initial : mapping, optional
        Named angles and rates (rad, rad/rad), see :func:`named_state`.
    steady : bool
        Start on the periodic solution (:func:`ggopt.core.analysis.floquet.periodic_solution`).
    method, rtol, samples_per_orbit
        As :func:`simulate`.
    spacecraft : Spacecraft
        The description (docs/spacecraft.md) whose keys ``params`` holds.
    progress : callable, optional
        Passed to :func:`simulate` for the main run.
    """
    from .evaluate import evaluate

    _check_run(orbits, method, rtol)
    _e_batch(e, 1)
    given = [(mode is not None or amplitude is not None), bool(initial), bool(steady)]
    if sum(given) > 1:
        raise SimulationError("initial state given twice; valid: one of mode/amplitude, initial, steady")
    eqs, p = group_equations(group, params, model, spacecraft=spacecraft)
    lin = eqs.linearize(p)
    if steady:
        from .floquet import periodic_solution

        x0 = periodic_solution(eqs, p, e, rtol=rtol, method=method, strict=True).x0
    elif initial:
        x0 = named_state(eqs.coordinates, initial, 1)
    else:
        x0 = mode_state(lin, 0 if mode is None else mode, np.radians(1.0) if amplitude is None else amplitude)
    sim = simulate(eqs, p, x0, orbits, e, method=method, rtol=rtol, samples_per_orbit=samples_per_orbit,
                   progress=progress)
    lx = linear_prediction(lin, x0, sim.gamma, e)[0]
    ev = evaluate(group, {k: v for k, v in params.items()}, spacecraft=spacecraft)
    pitch = "theta" in eqs.coordinates
    measured: dict = {"t_half_orbits": None, "period_orbits": None}
    decay = None
    if e == 0.0:  # a growing motion is measured up to 10 times its start (or its tumble)
        decay = measure_decay(sim, lin)
        measured.update(t_half_orbits=float(decay.t_half[0]), period_orbits=float(decay.period[0]))
    # the linear theory of the mode the measurement projects on: the least-damped mode the start
    # excites (ggopt.core.evaluate's least-damped for a mode start, tests: to 1e-8, unless modes tie)
    j0 = int(decay.mode[0]) if decay is not None else int(_pair_index(lin.eigenvalues)[0, 0])
    s0 = lin.eigenvalues[0, j0]
    linear: dict = {"t_half_orbits": float(np.log(2) / (-TWO_PI * s0.real)) if s0.real < -1e-12 else float("inf"),
                    "period_orbits": float(1 / abs(s0.imag)) if abs(s0.imag) > 1e-12 else float("inf")}
    if model != "rigid":
        linear["evaluate_t_half_orbits"] = float(ev.t_half()[0])
    if pitch and e > 0 and group != "lateral":
        amp = float(steady_amplitude(sim, "theta")[0]) if not sim.tumbled[0] else float("nan")
        measured.update(pitch_amplitude_deg=float(np.degrees(amp)), pitch_over_e=amp / e)
        # the linearization of the same equations
        Qt = float(np.abs(lin.forced()[0, eqs.coordinates.index("theta")]))
        stable = bool(np.all(lin.eigenvalues.real < -1e-12))
        Qt = Qt if (stable or model == "rigid") else float("inf")
        linear.update(pitch_amplitude_deg=float(np.degrees(Qt * e)), pitch_over_e=Qt)
    # self-check: the same start, no dampers, e = 0, one orbit
    eq0, pp0 = group_equations(group, params, model, spacecraft=spacecraft, damped=False)
    chk = simulate(eq0, pp0, x0, min(float(orbits), 1.0), 0.0, method=method, rtol=rtol, samples_per_orbit=100)
    check = {"jacobi_drift": None if chk.tumbled[0] else float(chk.jacobi_drift[0]), "orbits": min(float(orbits), 1.0)}
    if sim.jacobi is not None:
        J = sim.jacobi[0][np.isfinite(sim.jacobi[0])]
        check["jacobi_max_rise"] = float(np.max(np.diff(J), initial=0.0) / max(abs(J[0]), 1e-300)) if J.size > 1 else 0.0
    return Run(group, model, float(e), sim, lin, x0[0], lx, decay, measured, linear, check)
