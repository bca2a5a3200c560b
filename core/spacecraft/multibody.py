"""Equations of motion of any tree of rigid bodies in orbit (docs/model.md section 8).

One derivation, two products, from a :class:`~ggopt.core.spacecraft.description.Spacecraft`:

- :class:`NonlinearEquations`: ``M(q) q'' = forces(gamma, q, q', e)`` for any
  0 <= e < 1, the true anomaly gamma as the independent variable (primes are
  d/d gamma), for a time-domain simulator;
- :func:`linearize`: the exact linearization about the equilibrium in a circular
  orbit, ``M q'' + (D + G) q' + K q = e (f_s sin gamma + f_c cos gamma)``.

Method: exact numeric kinematics (docs/spacecraft.md, "Derivation"). Every
rotation of the tree is a chain of elementary rotations about unit axes; the
hub's attitude is the 3-2-1 sequence R = Rz(psi) Ry(theta) Rx(phi) (yaw, then
pitch, then roll, each about the turned axes), so that for small angles phi,
theta, psi are right-handed rotations about x, y, z as in the paper. For the
elementary rotation r with world axis u_r and pivot o_r, a point x beyond it
moves with dx/dq_r = u_r x (x - o_r) and, for r before s on its path,
d2x/dq_r dq_s = u_r x (u_s x (x - o_s)); orientations obey dR/dq_r = [u_r x] R
and d2R/dq_r dq_s = [u_r x][u_s x] R. These closed forms give the mass matrix,
the velocity terms (Kane's equations, with the orbiting frame's rotation
Omega = -omega y) and the Hessian of the potential exactly, without finite
differences and without symbolic algebra, vectorized over N designs.

Positions are about the whole spacecraft's mass centre: every body's position
is taken relative to c(q) = sum m x / m, and its partial velocities are
J_x - J_c. Per unit mass, the potential of gravity gradient and centrifugal
field in a circular orbit is V = (y^2 - 3 z^2)/2 (docs/model.md section 8).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Mapping

import numpy as np

from ..errors import GGoptError
from .description import Spacecraft, evaluate_expr
from .vectors import cross as _cross, skew as _skew

__all__ = [
    "NonlinearEquations",
    "nonlinear_equations",
    "Linearization",
    "linearize",
    "TrimError",
    "RotationTree",
]

_Y = np.array([0.0, 1.0, 0.0])
_Z = np.array([0.0, 0.0, 1.0])
#: V = r^T P r / 2 per unit mass (docs/model.md section 8).
_P = np.diag([0.0, 1.0, -3.0])


class TrimError(GGoptError, ValueError):
    """No equilibrium near q = 0: names the generalized force that does not vanish."""


def _rot(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues: rotation by ``angle`` (N,) about the unit ``axis`` (3,), shape (N, 3, 3)."""
    A = _skew(axis)
    s, c = np.sin(angle), np.cos(angle)
    return np.eye(3) + s[:, None, None] * A + (1.0 - c)[:, None, None] * (A @ A)


def _mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Batched matrix-vector product (..., 3, 3) @ (..., 3)."""
    return np.einsum("...ij,...j->...i", A, x)


@dataclass
class _Kin:
    """Kinematics of one configuration q for N designs."""

    R: np.ndarray  # (N, B, 3, 3) body orientations
    o: np.ndarray  # (N, B, 3) body origins (hinge points)
    x: np.ndarray  # (N, B, 3) body mass centres (not yet about the spacecraft's)
    c: np.ndarray  # (N, 3) spacecraft mass centre
    u: np.ndarray  # (N, nr, 3) world axes of the elementary rotations
    Iw: np.ndarray  # (N, B, 3, 3) central inertias in frame axes
    Jx: np.ndarray  # (N, B, 3, n) partial velocities of the mass centres
    Jr: np.ndarray  # (N, B, 3, n) the same about the spacecraft's mass centre
    Jw: np.ndarray  # (N, B, 3, n) partial angular velocities


class RotationTree:
    """The tree flattened to elementary rotations, once per description."""

    def __init__(self, sc: Spacecraft):
        self.spacecraft = sc
        self.coordinates = sc.coordinates
        self.n = len(self.coordinates)
        index = {b.name: i for i, b in enumerate(sc.bodies)}
        self.parent = [None if b.parent is None else index[b.parent] for b in sc.bodies]
        self.B = len(sc.bodies)
        rot_axis, rot_coord, rot_body = [], [], []
        self.path: list[list[int]] = []
        self.body_rots: list[list[int]] = []
        coord = {name: i for i, name in enumerate(self.coordinates)}
        for k, b in enumerate(sc.bodies):
            if k == 0:
                # 3-2-1: psi about z, then theta about the turned y, then phi about the turned x.
                chain = [(_Z, "psi"), (_Y, "theta"), (np.array([1.0, 0.0, 0.0]), "phi")]
            else:
                chain = list(zip((np.asarray(a, float) for a in b.axes), b.coordinates))
            own = []
            for axis, name in chain:
                own.append(len(rot_axis))
                rot_axis.append(axis / np.sqrt(axis @ axis))
                rot_coord.append(coord[name])
                rot_body.append(k)
            self.body_rots.append(own)
            base = [] if self.parent[k] is None else self.path[self.parent[k]]
            self.path.append(base + own)
        self.rot_axis = np.array(rot_axis)
        self.rot_coord = np.array(rot_coord)
        self.rot_body = np.array(rot_body)
        self.nr = len(rot_axis)
        # the rotations before r on its path (r's axis is fixed in their product)
        self.pre = []
        for r in range(self.nr):
            p = self.path[self.rot_body[r]]
            self.pre.append(p[: p.index(r)])
        self.on_path = np.zeros((self.B, self.nr), dtype=bool)
        for k in range(self.B):
            self.on_path[k, self.path[k]] = True
        # damping and stiffness per coordinate (the hub's are zero)
        self.damping = [0.0] * self.n
        self.stiffness = [0.0] * self.n
        for b in sc.bodies[1:]:
            for name, d, s in zip(b.coordinates, b.damping, b.stiffness):
                self.damping[coord[name]] = d
                self.stiffness[coord[name]] = s

    # -- mass properties ---------------------------------------------------
    def batch(self, params: Mapping[str, object]) -> tuple[dict, int, type]:
        arrays = {k: np.atleast_1d(np.asarray(v)) for k, v in params.items()}
        n = max((a.shape[0] for a in arrays.values()), default=1)
        dtype = np.result_type(float, *arrays.values())
        return {k: np.broadcast_to(a, (n,)) for k, a in arrays.items()}, n, dtype

    def mass_properties(self, p: dict, N: int, dtype):
        """Per body: mass (N, B), centre (N, B, 3), central inertia (N, B, 3, 3) in body axes, hinge (N, B, 3)."""
        m = np.zeros((N, self.B), dtype)
        first = np.zeros((N, self.B, 3), dtype)
        second = np.zeros((N, self.B, 3, 3), dtype)  # int rho rho^T dm about the body origin
        hinge = np.zeros((N, self.B, 3), dtype)

        def vec(v):
            return np.stack([np.broadcast_to(evaluate_expr(e, p), (N,)).astype(dtype) for e in v], -1)

        def num(e):
            return np.broadcast_to(evaluate_expr(e, p), (N,)).astype(dtype)

        for k, body in enumerate(self.spacecraft.bodies):
            hinge[:, k] = vec(body.hinge)
            for part in body.parts:
                a = vec(part.a)
                if part.kind == "rod":
                    d = vec(part.b) - a
                    L = np.sqrt(np.einsum("ni,ni->n", d, d))
                    mass = num(part.mass) * L
                    centre = a + 0.5 * d
                    S = mass[:, None, None] / 12.0 * np.einsum("ni,nj->nij", d, d)
                else:
                    mass = num(part.mass)
                    centre = a
                    mom = vec(part.inertia) if part.kind == "solid" else np.zeros((N, 3), dtype)
                    S = np.zeros((N, 3, 3), dtype)
                    half = 0.5 * mom.sum(-1)
                    for i in range(3):
                        S[:, i, i] = half - mom[:, i]  # second moment from principal moments
                m[:, k] += mass
                first[:, k] += mass[:, None] * centre
                second[:, k] += S + mass[:, None, None] * np.einsum("ni,nj->nij", centre, centre)
        safe = np.where(m == 0, 1.0, m)
        cen = first / safe[..., None]
        Sc = second - m[..., None, None] * np.einsum("nki,nkj->nkij", cen, cen)
        tr = np.einsum("nkii->nk", Sc)
        I = tr[..., None, None] * np.eye(3) - Sc
        return m, cen, I, hinge

    # -- kinematics ----------------------------------------------------------
    def kinematics(self, q: np.ndarray, props) -> _Kin:
        m, cen, Ib, hinge = props
        N, dtype = q.shape[0], np.result_type(q, cen)
        R = np.zeros((N, self.B, 3, 3), dtype)
        o = np.zeros((N, self.B, 3), dtype)
        u = np.zeros((N, self.nr, 3), dtype)
        for k in range(self.B):
            pk = self.parent[k]
            if pk is None:
                Rc = np.broadcast_to(np.eye(3), (N, 3, 3)).astype(dtype)
            else:
                Rc = R[:, pk]
                o[:, k] = o[:, pk] + _mv(Rc, hinge[:, k])
            for r in self.body_rots[k]:
                a = self.rot_axis[r]
                u[:, r] = Rc @ a
                Rc = Rc @ _rot(a, q[:, self.rot_coord[r]])
            R[:, k] = Rc
        x = o + _mv(R, cen)
        mt = m.sum(1)
        c = np.einsum("nk,nki->ni", m, x) / mt[:, None]
        Iw = R @ Ib @ np.swapaxes(R, -1, -2)
        Jx = np.zeros((N, self.B, 3, self.n), dtype)
        Jw = np.zeros((N, self.B, 3, self.n), dtype)
        for k in range(self.B):
            for r in self.path[k]:
                j = self.rot_coord[r]
                Jw[:, k, :, j] = u[:, r]
                Jx[:, k, :, j] = _cross(u[:, r], x[:, k] - o[:, self.rot_body[r]])
        Jc = np.einsum("nk,nkij->nij", m, Jx) / mt[:, None, None]
        Jr = Jx - Jc[:, None]
        return _Kin(R, o, x, c, u, Iw, Jx, Jr, Jw)

    def mass_matrix(self, kin: _Kin, m: np.ndarray) -> np.ndarray:
        M = np.einsum("nk,nkil,nkim->nlm", m, kin.Jr, kin.Jr)
        M = M + np.einsum("nkil,nkij,nkjm->nlm", kin.Jw, kin.Iw, kin.Jw)
        return M

    def joint_values(self, p: dict, N: int, dtype):
        c = np.stack([np.broadcast_to(evaluate_expr(e, p), (N,)).astype(dtype) for e in self.damping], -1)
        k = np.stack([np.broadcast_to(evaluate_expr(e, p), (N,)).astype(dtype) for e in self.stiffness], -1)
        return c, k

    # -- forces --------------------------------------------------------------
    def tau_forces(self, kin, m, q, qd, Omega, Omegadot, n2, c, k):
        """Generalized forces except M q-double-dot, time tau = omega_0 t (Kane's equations)."""
        N = q.shape[0]
        w = np.einsum("nkil,nl->nki", kin.Jw, qd)  # relative angular velocities
        v = np.einsum("nkil,nl->nki", kin.Jx, qd)  # mass-centre velocities (hub origin fixed)
        qdr = qd[:, self.rot_coord]  # (N, nr) rates per elementary rotation
        uq = kin.u * qdr[..., None]
        wpre = np.zeros((N, self.nr, 3), uq.dtype)
        for r in range(self.nr):
            if self.pre[r]:
                wpre[:, r] = uq[:, self.pre[r]].sum(1)
        du = _cross(wpre, kin.u)  # d u_r / dt
        # velocity of each body's origin (its hinge point)
        vo = np.zeros_like(kin.o)
        for b in range(1, self.B):
            pb = self.parent[b]
            for r in self.path[pb]:
                vo[:, b] += _cross(uq[:, r], kin.o[:, b] - kin.o[:, self.rot_body[r]])
        bw = np.zeros_like(w)
        bx = np.zeros_like(v)
        for b in range(self.B):
            for r in self.path[b]:
                rb = self.rot_body[r]
                bw[:, b] += du[:, r] * qdr[:, r, None]
                bx[:, b] += (_cross(du[:, r], kin.x[:, b] - kin.o[:, rb])
                             + _cross(kin.u[:, r], v[:, b] - vo[:, rb])) * qdr[:, r, None]
        Om = Omega[:, None, :]
        Omd = Omegadot[:, None, :]
        r_ = kin.x - kin.c[:, None]
        grav = n2[:, None, None] * (3.0 * r_[..., 2:3] * _Z - r_)
        lin = m[..., None] * (bx + 2.0 * _cross(Om, v) + _cross(Om, _cross(Om, r_))
                              + _cross(Omd, r_) - grav)
        wa = Om + w
        Iz = kin.Iw[..., 2]
        ang = (_mv(kin.Iw, bw + Omd + _cross(Om, w)) + _cross(wa, _mv(kin.Iw, wa))
               - 3.0 * n2[:, None, None] * _cross(_Z, Iz))
        F = -np.einsum("nkil,nki->nl", kin.Jr, lin) - np.einsum("nkil,nki->nl", kin.Jw, ang)
        return F - c * qd - k * q

    # -- potential -----------------------------------------------------------
    def potential_gradient(self, kin, m, q, k):
        """dU/dq of U = sum of r^T P r / 2 over the mass + springs (circular orbit)."""
        r_ = kin.x - kin.c[:, None]
        g = np.einsum("nk,nki,ij,nkjl->nl", m, r_, _P, kin.Jr)
        Sw = 0.5 * np.einsum("nkii->nk", kin.Iw)[..., None, None] * np.eye(3) - kin.Iw
        for b in range(self.B):
            for r in self.path[b]:
                j = self.rot_coord[r]
                g[:, j] += np.einsum("ij,njk,nki->n", _P, _skew(kin.u[:, r]), Sw[:, b])
        return g + k * q

    def potential_hessian(self, kin, m, k):
        """d2U/dq2, exact from the second-order kinematics (see the module docstring)."""
        r_ = kin.x - kin.c[:, None]
        H = np.einsum("nk,nkil,ij,nkjm->nlm", m, kin.Jr, _P, kin.Jr)
        Sw = 0.5 * np.einsum("nkii->nk", kin.Iw)[..., None, None] * np.eye(3) - kin.Iw
        U = _skew(kin.u)  # (N, nr, 3, 3)
        Pr = np.einsum("ij,nkj->nki", _P, r_)  # P r per body
        for b in range(self.B):
            path = self.path[b]
            for ia, a in enumerate(path):
                for s in path[ia:]:
                    d = kin.x[:, b] - kin.o[:, self.rot_body[s]]
                    xab = _cross(kin.u[:, a], _cross(kin.u[:, s], d))
                    val = m[:, b] * np.einsum("ni,ni->n", Pr[:, b], xab)
                    W = Sw[:, b]
                    inner = U[:, s] @ W - W @ U[:, s]
                    val = val + np.einsum("ij,njk,nki->n", _P, U[:, a], inner)
                    i, j = self.rot_coord[a], self.rot_coord[s]
                    H[:, i, j] += val
                    if i != j:
                        H[:, j, i] += val
        idx = np.arange(self.n)
        H[:, idx, idx] += k
        return H

    def gyroscopic(self, kin, m, Omega):
        """G: the coefficient of q' of the Coriolis and gyroscopic forces (skew)."""
        Os = _skew(Omega)  # (3, 3)
        G = 2.0 * np.einsum("nk,nkil,ij,nkjm->nlm", m, kin.Jr, Os, kin.Jr)
        IO = _mv(kin.Iw, Omega)  # (N, B, 3)
        inner = kin.Iw @ Os + Os @ kin.Iw - _skew(IO)
        return G + np.einsum("nkil,nkij,nkjm->nlm", kin.Jw, inner, kin.Jw)


class NonlinearEquations:
    """The nonlinear equations of motion of one description, ``M(q) q'' = forces``.

    Attributes
    ----------
    coordinates : tuple of str
        Hub first: phi, theta, psi (3-2-1 sequence, module docstring), then the
        joints' coordinates in the description's order (rad).
    n : int
        The number of coordinates.

    Notes
    -----
    Independent variable: the true anomaly gamma; primes are d/d gamma. The
    orbit is Keplerian with eccentricity e, nondimensional with omega_0^2 =
    mu/p^3 (docs/model.md section 8): the frame's rate is omega = (1 + e cos
    gamma)^2 and the gravity-gradient factor (g_0/R) = (1 + e cos gamma)^3.
    With nu = d gamma / d tau = (1 + e cos gamma)^2 and tau = omega_0 t, the
    equations in tau, M q_tau_tau = F(q, nu q'), become
    M q'' = F / nu^2 - (nu'/nu) M q'.
    """

    def __init__(self, spacecraft: Spacecraft):
        self.spacecraft = spacecraft
        self._c = RotationTree(spacecraft)
        self.coordinates: tuple[str, ...] = self._c.coordinates
        self.n: int = self._c.n
        self._cache = None

    def linearize(self, params) -> "Linearization":
        """The exact linearization of these equations about the equilibrium, e = 0
        (:func:`ggopt.core.spacecraft.linear.linearize` of the spacecraft).

        Parameters
        ----------
        params : mapping of str to ndarray (N,)
        """
        from .linear import linearize

        return linearize(self.spacecraft, params)

    def _setup(self, q, params, *extra):
        p, N, dtype = self._c.batch(params)
        q = np.asarray(q)
        if q.ndim == 1:
            q = q[None]
        N = max(N, q.shape[0], *(np.atleast_2d(a).shape[0] for a in extra))
        dtype = np.result_type(dtype, q, *extra)
        p = {k: np.broadcast_to(v, (N,)) for k, v in p.items()}
        q = np.broadcast_to(q, (N, self.n)).astype(dtype)
        # the mass distribution depends on the design only: a simulator calls with the same design
        # at every step, so the last one is kept (compared by value)
        key = (N, np.dtype(dtype).str, tuple((k, np.ascontiguousarray(v).tobytes()) for k, v in sorted(p.items())))
        cached = self._cache  # one attribute: a (key, value) pair read and written whole
        if cached is None or cached[0] != key:
            cached = self._cache = (key, self._c.mass_properties(p, N, dtype))
        return p, N, dtype, q, cached[1]

    def mass_matrix(self, q, params) -> np.ndarray:
        """M(q), shape (N, n, n), symmetric positive definite (m_b a^2).

        Parameters
        ----------
        q : ndarray, shape (N, n)
            Coordinates (rad).
        params : dict of str to ndarray, shape (N,)
            Every design key of the description.
        """
        p, N, dtype, q, props = self._setup(q, params)
        kin = self._c.kinematics(q, props)
        return self._c.mass_matrix(kin, props[0])

    def forces(self, gamma, q, qd, params, e: float = 0.0) -> np.ndarray:
        """Everything but M q'': ``M(q) q'' = forces``, shape (N, n).

        Gravity gradient on every body, Coriolis and centrifugal terms of the
        orbiting frame, the frame's angular acceleration (e > 0), hinge
        dampers and springs (docs/model.md section 8).

        Parameters
        ----------
        gamma : float or ndarray, shape (N,)
            True anomaly (rad).
        q, qd : ndarray, shape (N, n)
            Coordinates (rad) and their derivatives d/d gamma.
        params : dict of str to ndarray, shape (N,)
        e : float
            Orbit eccentricity, 0 <= e < 1.

        Returns
        -------
        ndarray, shape (N, n)
            In m_b a^2 omega_0^2 per (rad of gamma)^2.
        """
        p, N, dtype, q, props = self._setup(q, params, qd)
        qd = np.broadcast_to(np.asarray(qd), (N, self.n)).astype(dtype)
        g = np.broadcast_to(np.asarray(gamma, float), (N,))
        ec = 1.0 + e * np.cos(g)
        nu = ec**2
        nup = -2.0 * e * np.sin(g) * ec
        kin = self._c.kinematics(q, props)
        m = props[0]
        c, k = self._c.joint_values(p, N, dtype)
        Omega = -nu[:, None] * _Y
        Omegadot = -(nu * nup)[:, None] * _Y
        F = self._c.tau_forces(kin, m, q, nu[:, None] * qd, Omega, Omegadot, ec**3, c, k)
        M = self._c.mass_matrix(kin, m)
        return F / (nu**2)[:, None] - (nup / nu)[:, None] * np.einsum("nij,nj->ni", M, qd)

    def jacobi(self, q, qd, params) -> np.ndarray:
        """The Jacobi integral (e = 0), shape (N,): conserved without damping.

        h = q'^T M q' / 2 + U(q), with U the potential of gravity gradient,
        centrifugal field (V = (y^2 - 3 z^2)/2 per unit mass, docs/model.md
        section 8) and springs (m_b a^2 omega_0^2).
        """
        p, N, dtype, q, props = self._setup(q, params, qd)
        qd = np.broadcast_to(np.asarray(qd), (N, self.n)).astype(dtype)
        kin = self._c.kinematics(q, props)
        m = props[0]
        _, k = self._c.joint_values(p, N, dtype)
        M = self._c.mass_matrix(kin, m)
        return 0.5 * np.einsum("ni,nij,nj->n", qd, M, qd) + self._potential(kin, m, q, k)

    def _potential(self, kin, m, q, k):
        r_ = kin.x - kin.c[:, None]
        Sw = 0.5 * np.einsum("nkii->nk", kin.Iw)[..., None, None] * np.eye(3) - kin.Iw
        U = 0.5 * np.einsum("nk,nki,ij,nkj->n", m, r_, _P, r_) + 0.5 * np.einsum("ij,nkji->n", _P, Sw)
        return U + 0.5 * np.einsum("ni,ni->n", k, q * q)


def nonlinear_equations(spacecraft: Spacecraft) -> NonlinearEquations:
    """The :class:`NonlinearEquations` of a description, cached per description."""
    from .description import derived

    return derived(spacecraft, "nonlinear", NonlinearEquations)


@dataclass(frozen=True)
class Linearization:
    """The linear equations about the (trimmed) equilibrium, circular orbit, N designs.

    ``M q'' + (D + G) q' + K q = e (forcing_sin sin gamma + forcing_cos cos gamma)``

    Attributes
    ----------
    coordinates : tuple of str
    trim : ndarray, shape (N, n)
        The equilibrium (rad); zeros where q = 0 is one.
    M, D, G, K : ndarray, shape (N, n, n)
        Inertia (SPD), hinge damping (symmetric), gyroscopic (skew), stiffness
        (symmetric), in m_b a^2 and omega_0 = 1.
    forcing_sin, forcing_cos : ndarray, shape (N, n)
        First-order eccentricity forcing per unit e (docs/model.md section 8).
    axes : ndarray, shape (N, n, 3)
        Each coordinate's rotation axis in the frame at the equilibrium.
    """

    coordinates: tuple
    trim: np.ndarray
    M: np.ndarray
    D: np.ndarray
    G: np.ndarray
    K: np.ndarray
    forcing_sin: np.ndarray
    forcing_cos: np.ndarray
    axes: np.ndarray

    @property
    def F(self) -> np.ndarray:
        """The forcing as one complex vector, (N, n): e Im(F e^{i gamma}) = e (forcing_sin sin gamma +
        forcing_cos cos gamma), so F = forcing_sin + i forcing_cos (docs/model.md section 3's form)."""
        return self.forcing_sin + 1j * self.forcing_cos

    @property
    def A(self) -> np.ndarray:
        """The state matrix of x = (q, q'): [[0, I], [-M^-1 K, -M^-1 (D + G)]], shape (N, 2n, 2n)."""
        n = len(self.coordinates)
        N = self.M.shape[0]
        Minv = np.linalg.inv(self.M)
        A = np.zeros((N, 2 * n, 2 * n))
        A[:, :n, n:] = np.eye(n)
        A[:, n:, :n] = -Minv @ self.K
        A[:, n:, n:] = -Minv @ (self.D + self.G)
        return A

    @cached_property
    def _modes(self):
        """(s, V, W) of :attr:`A`: eigenvalues least damped first (largest Re s, then Im s >= 0 first),
        right eigenvectors (columns) and the rows of their inverse."""
        s, V = np.linalg.eig(self.A)
        idx = np.stack([np.lexsort((-np.imag(si), -np.round(np.real(si), 12))) for si in s])
        s = np.take_along_axis(s, idx, 1)
        V = np.take_along_axis(V, idx[:, None, :], 2)
        return s, V, np.linalg.inv(V)

    @property
    def eigenvalues(self) -> np.ndarray:
        """Of the state matrix, (N, 2n) complex, least damped first (largest Re s, then Im s >= 0 first)."""
        return self._modes[0]

    @property
    def right(self) -> np.ndarray:
        """Right eigenvectors (columns, in the order of :attr:`eigenvalues`), (N, 2n, 2n)."""
        return self._modes[1]

    @property
    def left(self) -> np.ndarray:
        """The rows of the inverse of :attr:`right`: the modal coordinate of mode j is z_j = left[:, j] . x."""
        return self._modes[2]

    def forced(self) -> np.ndarray:
        """Q with the steady response q = e Im(Q e^{i gamma}): (K - M + i (D + G)) Q = F, shape (N, n)."""
        return np.linalg.solve(self.K - self.M + 1j * (self.D + self.G), self.F[..., None])[..., 0]

    def restrict(self, coordinates) -> "Linearization":
        """The equations of some coordinates, the others locked at zero (their rows and columns removed).

        Parameters
        ----------
        coordinates : sequence of str
            The coordinates kept, in the order given.
        """
        idx = np.array([self.coordinates.index(c) for c in coordinates], dtype=int)
        if len(idx) == len(self.coordinates) and (idx == np.arange(len(idx))).all():
            return self

        def sq(a):
            return a[:, idx][:, :, idx]

        return Linearization(tuple(coordinates), self.trim[:, idx], sq(self.M), sq(self.D), sq(self.G), sq(self.K),
                             self.forcing_sin[:, idx], self.forcing_cos[:, idx], self.axes[:, idx])


def linearize(spacecraft: Spacecraft, params: Mapping[str, object], *, trim_tol: float = 1e-12,
              max_trim: float = 0.5) -> Linearization:
    """Exact linearization about the equilibrium in a circular orbit (docs/model.md section 8).

    Parameters
    ----------
    spacecraft : Spacecraft
    params : mapping of str to float or ndarray, shape (N,)
        Every design key of the description.
    trim_tol : float
        A generalized force below ``trim_tol`` times the spacecraft's inertia
        scale counts as zero.
    max_trim : float
        The largest trim angle (rad) that counts as "nearby" (default 0.5 rad,
        about 29 degrees: beyond it the small-angle model is not the one asked for).

    Returns
    -------
    Linearization

    Raises
    ------
    TrimError
        If q = 0 is not an equilibrium and Newton's method on the generalized
        forces finds none within ``max_trim`` rad, naming the coordinate whose
        generalized force does not vanish.
    """
    eq = nonlinear_equations(spacecraft)
    cc = eq._c
    p, N, dtype = cc.batch(params)
    props = cc.mass_properties(p, N, dtype)
    m = props[0]
    c, k = cc.joint_values(p, N, dtype)
    q = np.zeros((N, eq.n), dtype)
    kin = cc.kinematics(q, props)
    M = cc.mass_matrix(kin, m)
    scale = np.einsum("nii->n", M).real
    g = cc.potential_gradient(kin, m, q, k)
    need = np.abs(g).max(axis=1) > trim_tol * scale
    if need.any():
        q = _trim(cc, props, k, q, g, need, scale, trim_tol, max_trim)
        kin = cc.kinematics(q, props)
        M = cc.mass_matrix(kin, m)
    K = cc.potential_hessian(kin, m, k)
    G = cc.gyroscopic(kin, m, -_Y)
    idx = np.arange(eq.n)
    D = np.zeros_like(M)
    D[:, idx, idx] = c
    # First order in e (docs/model.md section 8 and NonlinearEquations): the frame's
    # angular acceleration 2 e sin(gamma) about y, and (g_0/R)/omega^2 = 1 - e cos(gamma).
    r_ = kin.x - kin.c[:, None]
    fy = -(np.einsum("nk,nkil,nki->nl", m, kin.Jr, _cross(_Y, r_))
           + np.einsum("nkil,nki->nl", kin.Jw, kin.Iw[..., 1]))
    grav = 3.0 * r_[..., 2:3] * _Z - r_
    Qg = (np.einsum("nk,nkil,nki->nl", m, kin.Jr, grav)
          + 3.0 * np.einsum("nkil,nki->nl", kin.Jw, _cross(_Z, kin.Iw[..., 2])))
    Qs = -k * q
    axes = np.zeros((N, eq.n, 3), dtype)
    axes[:, cc.rot_coord] = kin.u
    return Linearization(eq.coordinates, q, M, D, G, K, 2.0 * fy, -(Qg + 4.0 * Qs), axes)


def _trim(cc, props, k, q, g, need, scale, tol, max_trim):
    """Newton's method on the generalized forces dU/dq = 0 for the designs that need it."""
    m = props[0]
    q = q.copy()
    g0 = g.copy()
    for _ in range(60):
        kin = cc.kinematics(q, props)
        g = cc.potential_gradient(kin, m, q, k)
        res = np.abs(g).max(axis=1)
        if not (res > tol * scale).any():
            break
        H = cc.potential_hessian(kin, m, k)
        try:
            step = np.linalg.solve(H, g[..., None])[..., 0]
        except np.linalg.LinAlgError:
            break
        step = np.where(np.abs(step).max(axis=1, keepdims=True) > 0.3,
                        step * 0.3 / np.abs(step).max(axis=1, keepdims=True), step)
        q = q - np.where((res > tol * scale)[:, None], step, 0.0)
        if np.abs(q).max() > max_trim:
            break
    kin = cc.kinematics(q, props)
    g = cc.potential_gradient(kin, m, q, k)
    bad = (np.abs(g).max(axis=1) > 1e3 * tol * scale) | (np.abs(q).max(axis=1) > max_trim)
    if bad.any():
        i = int(np.argmax(bad))
        j = int(np.argmax(np.abs(g0[i])))
        name = cc.coordinates[j]
        raise TrimError(
            f"{cc.spacecraft.name}: q = 0 is not an equilibrium (the generalized force on {name} is "
            f"{float(-g0[i, j].real):.6g} m_b a^2 omega_0^2{f' in design {i}' if len(q) > 1 else ''}) "
            f"and no equilibrium was found within {max_trim:g} rad; valid: a spacecraft with an equilibrium near q = 0"
        )
    return q
