"""The linearized equations of any spacecraft description, as SecondOrderSystems.

The production path of evaluate/sweep/optimize (docs/spacecraft.md):

1. :class:`LinearModel` generates, once per description, the exact linear
   equations about q = 0 in a circular orbit by running closed-form
   mass-moment formulas on a :class:`~ggopt.core.spacecraft.tape.Tape` (a traced,
   constant-folded, common-subexpression-shared program), then replays it for
   N designs at once. Every entry is an integral of the mass distribution,
   ``int (r - a)^T A (r - b) dm = tr(A S) - a^T A F - F^T A b + m a^T A b``
   with the body's mass m, first moment F and second moment S about the
   frame's origin, with the constant matrices A of the kinematics of
   :mod:`ggopt.core.spacecraft.multibody` (dr/dq_i = u_i x (r - o_i), d2r/dq_i dq_j =
   u_i x (u_j x (r - o_j))), minus the motion of the whole mass centre.
2. Where q = 0 is not an equilibrium, :func:`ggopt.core.spacecraft.multibody.linearize`
   finds the trim and linearizes there (numeric kinematics, the same formulas).
3. :func:`groups` splits the pitch-plane coordinates from the others where they
   decouple, and :func:`symmetry_map` finds the mirror symmetry (a half turn
   about y that swaps the upper and lower appendages) for the exact
   symmetric/antisymmetric blocks of docs/model.md section 6.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import GroupError
from .multibody import Linearization, RotationTree, linearize as _linearize_numeric
from .description import Spacecraft, evaluate_expr
from .system import Block, SecondOrderSystem
from .tape import Tape, is_traced, is_zero, sqrt
from .vectors import skew as _skew

__all__ = ["LinearModel", "linear_model", "linearize", "groups", "systems", "symmetry_map", "matrix_derivatives",
           "design_batch", "inertia_keys", "physical_rows", "GROUP_NAMES"]

GROUP_NAMES = ("longitudinal", "lateral", "three-axis")
_P = np.diag([0.0, 1.0, -3.0])  # V = r^T P r / 2, gravity gradient + centrifugal (docs/model.md section 8)
_PG = np.diag([1.0, 1.0, -2.0])  # gravity gradient alone
_Y = np.array([0.0, 1.0, 0.0])


_OMEGA = _skew(-_Y)  # the frame's angular velocity (-y, in units of the orbital rate), as a cross product


class _Moments:
    """m, F (3), S (3x3) of one body about the frame's origin, at rest (tape values)."""

    def __init__(self):
        self.m = 0.0
        self.F = [0.0, 0.0, 0.0]
        self.S = [[0.0] * 3 for _ in range(3)]

    def add(self, m, F, S):
        self.m = self.m + m
        self.F = [self.F[i] + F[i] for i in range(3)]
        self.S = [[self.S[i][j] + S[i][j] for j in range(3)] for i in range(3)]


def _bm(A, a, b, mo: _Moments):
    """int (r - a)^T A (r - b) dm for a constant 3x3 A (tape arithmetic)."""
    out = 0.0
    for i in range(3):
        for j in range(3):
            if A[i, j] != 0.0:
                Aij = float(A[i, j])
                out = out + Aij * (mo.S[i][j] - a[i] * mo.F[j] - mo.F[i] * b[j] + mo.m * a[i] * b[j])
    return out


def _mat_vec(A, v):
    return [sum((float(A[i, j]) * v[j] for j in range(3) if A[i, j] != 0.0), 0.0) for i in range(3)]


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _part_moments(part, o, ev):
    """m, F (3), S (3x3) of one part about the frame's origin, its body's origin at ``o`` (tape values).

    A rod's moments are those of a uniform line from ``a`` to ``b``; a point's
    those of its mass at ``a``; a solid adds its central second moment,
    ``S_ii = (I_xx + I_yy + I_zz) / 2 - I_ii``, to a point's.
    """
    A = [o[i] + ev(part.a[i]) for i in range(3)]
    if part.kind == "rod":
        B = [o[i] + ev(part.b[i]) for i in range(3)]
        d = [B[i] - A[i] for i in range(3)]
        L = _dot(d, d)
        L = sqrt(L) if is_traced(L) else float(np.sqrt(L))
        m = ev(part.mass) * L
        F = [m * (A[i] + B[i]) * 0.5 for i in range(3)]
        S = [[m * ((A[i] * A[j] + B[i] * B[j]) / 3.0 + (A[i] * B[j] + B[i] * A[j]) / 6.0)
              for j in range(3)] for i in range(3)]
        return m, F, S
    m = ev(part.mass)
    F = [m * A[i] for i in range(3)]
    S = [[m * A[i] * A[j] for j in range(3)] for i in range(3)]
    if part.kind == "solid":
        mom = [ev(x) for x in part.inertia]
        half = (mom[0] + mom[1] + mom[2]) * 0.5
        for i in range(3):
            S[i][i] = S[i][i] + (half - mom[i])
    return m, F, S


def _body_moments(spacecraft: Spacecraft, cc: RotationTree, ev):
    """Every body's origin (its hinge) and :class:`_Moments`, at rest (every body's axes along the frame's).

    Returns
    -------
    origin : list of [3] tape values
    moments : list of _Moments
    """
    origin = []
    moments = []
    for k, body in enumerate(spacecraft.bodies):
        pk = cc.parent[k]
        o = [0.0, 0.0, 0.0] if pk is None else [origin[pk][i] + ev(body.hinge[i]) for i in range(3)]
        origin.append(o)
        mo = _Moments()
        for part in body.parts:
            mo.add(*_part_moments(part, o, ev))
        moments.append(mo)
    return origin, moments


@dataclass
class _Rotations:
    """What every entry of the rotations shares, at rest (tape values).

    Attributes
    ----------
    moments : list of _Moments
        Per body.
    mt : tape value
        The total mass.
    piv, U : list
        Per rotation r: its pivot (3) and the skew matrix of its axis.
    bodies_of : list of list of int
        Per rotation: the bodies it moves.
    on_path : ndarray of bool, shape (B, nr)
    T : list
        Per rotation: T_r = d(total first moment)/dq_r.
    PFc, PgFc, yFc : list
        P, P_g and y x applied to the total first moment.
    """

    moments: list
    mt: object
    piv: list
    U: list
    bodies_of: list
    on_path: np.ndarray
    T: list
    PFc: list
    PgFc: list
    yFc: list


def _first_moment_rates(moments, piv, U, bodies_of) -> list:
    """T_r = d(total first moment)/dq_r = sum over the moved bodies of u_r x (F - m o_r), per rotation."""
    T = []
    for r in range(len(piv)):
        acc = [0.0, 0.0, 0.0]
        for b in bodies_of[r]:
            mo = moments[b]
            w = [mo.F[i] - mo.m * piv[r][i] for i in range(3)]
            uw = _mat_vec(U[r], w)
            acc = [acc[i] + uw[i] for i in range(3)]
        T.append(acc)
    return T


def _rotations(cc: RotationTree, origin: list, moments: list) -> _Rotations:
    """The shared kinematics of the rotations (:class:`_Rotations`) from the bodies' origins and moments."""
    mt = sum((mo.m for mo in moments), 0.0)
    Fc = [sum((mo.F[i] for mo in moments), 0.0) for i in range(3)]
    nr = cc.nr
    u = cc.rot_axis
    piv = [origin[cc.rot_body[r]] for r in range(nr)]
    U = [_skew(u[r]) for r in range(nr)]
    bodies_of = [[b for b in range(cc.B) if cc.on_path[b, r]] for r in range(nr)]
    T = _first_moment_rates(moments, piv, U, bodies_of)
    return _Rotations(moments, mt, piv, U, bodies_of, cc.on_path, T,
                      _mat_vec(_P, Fc), _mat_vec(_PG, Fc), _mat_vec(_skew(_Y), Fc))


def _generalized_forces(rot: _Rotations, r: int) -> tuple:
    """(dV/dq_r, the gravity-gradient force Qg_r, the orbital-rate force fy_r) of rotation r at rest.

    Each is an integral over the bodies rotation r moves, minus the motion of
    the whole mass centre (docs/model.md section 8).
    """
    zero = [0.0, 0.0, 0.0]
    U, piv, moments, bodies, mt, T = rot.U, rot.piv, rot.moments, rot.bodies_of[r], rot.mt, rot.T
    g = sum((_bm(_P @ U[r], zero, piv[r], moments[b]) for b in bodies), 0.0)
    grad = g - _dot(rot.PFc, T[r]) / mt
    g = sum((_bm(_PG @ U[r], zero, piv[r], moments[b]) for b in bodies), 0.0)
    Qg = -(g - _dot(rot.PgFc, T[r]) / mt)
    g = sum((_bm(U[r].T @ _skew(_Y), piv[r], zero, moments[b]) for b in bodies), 0.0)
    fy = -(g - _dot(T[r], rot.yFc) / mt)
    return grad, Qg, fy


def _pair_entries(rot: _Rotations, r: int, s: int) -> tuple:
    """(M_rs, G_rs, G_sr, K_rs) of rotations r <= s at rest: the integrals over the bodies both move.

    Mass, gyroscopic (from the orbital rate) and stiffness (gravity gradient
    plus centrifugal, second derivatives of the potential) entries, each minus
    the motion of the whole mass centre; G_rr = 0 (a skew form).
    """
    zero = [0.0, 0.0, 0.0]
    U, piv, moments, mt, T = rot.U, rot.piv, rot.moments, rot.mt, rot.T
    both = [b for b in rot.bodies_of[r] if rot.on_path[b, s]]
    mrs = sum((_bm(U[r].T @ U[s], piv[r], piv[s], moments[b]) for b in both), 0.0)
    mrs = mrs - _dot(T[r], T[s]) / mt
    A = 2.0 * U[r].T @ _OMEGA @ U[s]
    grs = sum((_bm(A, piv[r], piv[s], moments[b]) for b in both), 0.0)
    grs = grs - 2.0 * _dot(T[r], _mat_vec(_OMEGA, T[s])) / mt
    if r == s:
        grs = 0.0  # a skew form vanishes on its diagonal
    gsr = 0.0 - grs
    Bq = U[r] @ U[s]
    krs = sum((_bm(U[r].T @ _P @ U[s], piv[r], piv[s], moments[b])
               + _bm(_P @ Bq, zero, piv[s], moments[b]) for b in both), 0.0)
    second = [0.0, 0.0, 0.0]
    for b in both:
        mo = moments[b]
        w = _mat_vec(Bq, [mo.F[t] - mo.m * piv[s][t] for t in range(3)])
        second = [second[t] + w[t] for t in range(3)]
    krs = krs - (_dot(T[r], _mat_vec(_P, T[s])) + _dot(rot.PFc, second)) / mt
    return mrs, grs, gsr, krs


def _rotation_entries(cc: RotationTree, rot: _Rotations) -> tuple:
    """M, G, K (n x n nested lists) and grad, Qg, fy (n) over every coordinate, joints' springs aside."""
    n = cc.n
    M = [[0.0] * n for _ in range(n)]
    G = [[0.0] * n for _ in range(n)]
    K = [[0.0] * n for _ in range(n)]
    grad = [0.0] * n
    Qg = [0.0] * n
    fy = [0.0] * n
    for r in range(cc.nr):
        i = cc.rot_coord[r]
        grad[i], Qg[i], fy[i] = _generalized_forces(rot, r)
        for s in range(r, cc.nr):
            j = cc.rot_coord[s]
            mrs, grs, gsr, krs = _pair_entries(rot, r, s)
            M[i][j] = M[j][i] = mrs
            G[i][j] = grs
            G[j][i] = gsr
            K[i][j] = K[j][i] = krs
    return M, G, K, grad, Qg, fy


class LinearModel:
    """The generated linear equations about q = 0 of one description (cached per description).

    Attributes
    ----------
    spacecraft : Spacecraft
    coordinates : tuple of str
    n_ops : int
        The number of array operations of one evaluation (after folding and sharing).
    """

    def __init__(self, spacecraft: Spacecraft):
        self.spacecraft = spacecraft
        cc = RotationTree(spacecraft)
        self._cc = cc
        self.coordinates = cc.coordinates
        n = self.n = cc.n
        tape = self._tape = Tape()
        p = {k: tape.var(k) for k in spacecraft.keys}
        ev = lambda e: evaluate_expr(e, p)  # noqa: E731
        origin, moments = _body_moments(spacecraft, cc, ev)
        rot = _rotations(cc, origin, moments)
        M, G, K, grad, Qg, fy = _rotation_entries(cc, rot)
        damping = [ev(e) for e in cc.damping]
        stiffness = [ev(e) for e in cc.stiffness]
        for i in range(n):
            K[i][i] = K[i][i] + stiffness[i]
        self.entries = dict(M=M, G=G, K=K, grad=grad, Qg=Qg, fy=fy, c=damping, k=stiffness, mass=rot.mt)
        axes = np.zeros((n, 3))
        axes[cc.rot_coord] = cc.rot_axis
        self.axes = axes
        self._find_pitch_plane()
        self._programs = {}
        self._blocks_cache = {}
        self.n_ops = self._program(tuple(range(n)))[0].n_ops

    def _find_pitch_plane(self):
        """Set ``pitch``, ``other`` and ``structurally_decoupled`` from the axes and the entries.

        The pitch-plane coordinates have their axes along y at rest; they
        decouple structurally when every coupling entry folded to the constant
        0 on the tape.
        """
        e = self.entries
        self.pitch = tuple(int(i) for i in np.flatnonzero(np.abs(self.axes[:, 1]) > 1.0 - 1e-12))
        self.other = tuple(i for i in range(self.n) if i not in self.pitch)
        cross = [X[i][j] for X in (e["M"], e["G"], e["K"]) for i in self.pitch for j in self.other]
        cross += [e["Qg"][j] for j in self.other] + [e["fy"][j] for j in self.other]
        self.structurally_decoupled = bool(self.pitch) and bool(self.other) and all(
            is_zero(x) for x in cross)

    def unforced(self, idx) -> bool:
        """Whether the coordinates ``idx`` feel no constant force at q = 0 for any design: their gravity-gradient
        and orbital-rate forces (``Qg``, ``fy``) folded to the constant 0 on the tape.

        Parameters
        ----------
        idx : sequence of int
            Coordinate indices.
        """
        return all(is_zero(self.entries[v][i]) for v in ("Qg", "fy") for i in idx)

    def symmetry_candidate(self):
        """The half-turn map of :func:`symmetry_map` at the default design (cached).

        Only a candidate: every batch's matrices are checked against it before
        its blocks are used, so a parameter that breaks the symmetry for some
        designs only costs the split, never the result.
        """
        if not hasattr(self, "_symmap"):
            self._symmap = symmetry_map(self.spacecraft, {k: np.array([v]) for k, v in self.spacecraft.defaults.items()})
        return self._symmap

    def identities(self, idx: tuple) -> tuple[bool, bool]:
        """(q = 0 is an equilibrium, the mirror split holds) as identities in the parameters, for ``idx``.

        Each entry is a rational function of the parameters (sqrt aside), so a
        relation that holds at 16 random parameter points, far apart, holds
        identically (the Schwartz-Zippel argument): checked once per
        description and group, then not per batch.
        """
        key = ("identities", tuple(idx))
        if key not in self._programs:
            rng = np.random.default_rng(20260101)
            n = 16
            sample = {k: v * rng.uniform(0.5, 1.5, n) + rng.uniform(0.05, 0.5, n)
                      for k, v in self.spacecraft.defaults.items()}
            with np.errstate(all="ignore"):
                g = self.evaluate(sample, n, idx)
                scale = np.abs(np.einsum("nii->n", g["M"]))
                equilibrium = bool((np.abs(g["grad"]).max(axis=1) <= 1e-12 * scale).all())
                symmap = self.symmetry_candidate()
                split = False
                if symmap is not None and all(symmap[j][0] in idx for j in idx):
                    m = len(idx)
                    DG = g["G"].copy()
                    DG[:, np.arange(m), np.arange(m)] += g["c"]
                    split = _verify_symmetry(symmap, tuple(idx), g["M"], DG, g["K"])
            self._programs[key] = (equilibrium, split)
        return self._programs[key]

    def keys_in(self, group: str) -> tuple[str, ...]:
        """The design keys that change the equations of ``group``, in the description's order (cached).

        A key enters where some entry of M, D + G, K or the forcing among the
        group's coordinates has a nonzero derivative with respect to it, exact
        (complex step) at 16 random designs around the defaults (a rational
        function that vanishes there vanishes identically, as in
        :meth:`identities`). ``i_hat`` cancels out of the paper's pitch
        equations and ``gamma1`` does not enter its roll-yaw ones (docs/model.md
        section 5).

        Raises
        ------
        GroupError
            For ``longitudinal`` or ``lateral`` when the pitch plane does not decouple.
        """
        key = ("keys", group)
        if key not in self._programs:
            if group == "three-axis":
                idx = tuple(range(self.n))
            elif not self.structurally_decoupled:
                raise GroupError(f"{self.spacecraft.name}: the {group} group does not exist: its pitch plane "
                                 "couples with roll-yaw; valid: three-axis")
            else:
                idx = self.pitch if group == "longitudinal" else self.other
            rng = np.random.default_rng(20260101)
            n = 16
            sample = {k: v * rng.uniform(0.5, 1.5, n) + rng.uniform(0.05, 0.5, n)
                      for k, v in self.spacecraft.defaults.items()}
            sel = np.ix_(range(n), idx, idx)
            found = []
            with np.errstate(all="ignore"):
                for k in self.spacecraft.keys:
                    d = matrix_derivatives(self.spacecraft, sample, k)
                    parts = [d[X][sel] for X in ("M", "DG", "K")] + [d[f][:, list(idx)] for f in ("forcing_sin", "forcing_cos")]
                    if any(np.any(np.abs(a) > 0.0) for a in parts):
                        found.append(k)
            self._programs[key] = tuple(found)
        return self._programs[key]

    def _program(self, idx: tuple, lean: bool = False):
        """The compiled tape of the entries among coordinates ``idx`` (and every generalized force).

        ``lean``: only M, G, K and the dampers (where the rest is known to vanish).
        """
        key = (idx, lean)
        if key not in self._programs:
            e = self.entries
            outs = [e[X][i][j] for X in ("M", "G", "K") for i in idx for j in idx]
            if lean:
                outs += [e["c"][i] for i in idx]
            else:
                outs += list(e["grad"]) + [e[v][i] for v in ("Qg", "fy", "c", "k") for i in idx] + [e["mass"]]
            self._programs[key] = (self._tape.compile(outs, broadcast=False), len(outs))
        return self._programs[key]

    def evaluate(self, params: Mapping[str, np.ndarray], n_designs: int | None = None, idx=None,
                 lean: bool = False) -> dict:
        """The generated quantities for N designs among coordinates ``idx`` (default all).

        Returns M, G, K (N, m, m), c (N, m) and, unless ``lean``, grad (N, n:
        every coordinate), Qg, fy, k (N, m) and the total mass (N,).
        """
        if n_designs is None:
            n_designs = max((np.shape(v)[0] if np.ndim(v) else 1) for v in params.values())
        idx = tuple(range(self.n)) if idx is None else tuple(idx)
        run, n_out = self._program(idx, lean)
        out = None
        if n_designs == 1 and all(np.isrealobj(v) for v in params.values()):
            # one design (an optimizer's step): the same operations on Python floats, without
            # numpy's per-call overhead; numpy's semantics (inf, nan) where Python's differ
            try:
                out = run({k: float(np.asarray(v).reshape(-1)[0]) for k, v in params.items()}, 1)
            except (ZeroDivisionError, OverflowError, ValueError):
                out = None
            if out is not None and any(isinstance(v, complex) for v in out):
                out = None
        if out is None:
            out = run(params, n_designs)
        dtype = np.result_type(float, *(v for v in out if isinstance(v, np.ndarray)))
        buf = np.empty((n_out, n_designs), dtype)
        for i, v in enumerate(out):
            buf[i] = v
        m, n = len(idx), self.n
        mm = m * m
        res = {}
        for a, X in enumerate(("M", "G", "K")):
            res[X] = buf[a * mm:(a + 1) * mm].T.reshape(n_designs, m, m)
        at = 3 * mm
        if lean:
            res["c"] = buf[at:at + m].T.copy()
        else:
            res["grad"] = buf[at:at + n].T.copy()
            at += n
            for v in ("Qg", "fy", "c", "k"):
                res[v] = buf[at:at + m].T.copy()
                at += m
            res["mass"] = buf[at]
        res["entry_major"] = {X: buf[a * mm:(a + 1) * mm] for a, X in enumerate(("M", "G", "K"))}
        return res


def linear_model(spacecraft: Spacecraft) -> LinearModel:
    """The :class:`LinearModel` of a description, generated once and cached in memory."""
    from .description import derived

    return derived(spacecraft, "linear", LinearModel)


def linearize(spacecraft: Spacecraft, params: Mapping[str, object], *, trim_tol: float = 1e-12,
              max_trim: float = 0.5) -> Linearization:
    """Exact linear equations about the equilibrium (docs/model.md section 8), N designs.

    q = 0 through the generated code where it is an equilibrium; otherwise the
    trim of :func:`ggopt.core.spacecraft.multibody.linearize` (Newton on the generalized
    forces), which raises :class:`~ggopt.core.spacecraft.multibody.TrimError` when there
    is none nearby.

    Parameters
    ----------
    spacecraft : Spacecraft
    params : mapping of str to ndarray, shape (N,)
        Every design key of the description.
    trim_tol : float
        A generalized force at q = 0 below trim_tol times tr M counts as zero.
    max_trim : float
        The largest trim angle (rad) that counts as nearby.

    Returns
    -------
    Linearization
    """
    lm = linear_model(spacecraft)
    arrays = {k: np.atleast_1d(np.asarray(v)) for k, v in params.items()}
    N = max((a.shape[0] for a in arrays.values()), default=1)  # no keys: one design
    arrays = {k: np.broadcast_to(a, (N,)) for k, a in arrays.items()}
    g = lm.evaluate(arrays, N)
    scale = np.abs(np.einsum("nii->n", g["M"]))
    if (np.abs(g["grad"]).max(axis=1) > trim_tol * scale).any():
        return _linearize_numeric(spacecraft, arrays, trim_tol=trim_tol, max_trim=max_trim)
    n = lm.n
    D = np.zeros_like(g["M"])
    D[:, np.arange(n), np.arange(n)] = g["c"]
    return Linearization(lm.coordinates, np.zeros((N, n)), g["M"], D, g["G"], g["K"],
                         2.0 * g["fy"], -g["Qg"], np.broadcast_to(lm.axes, (N, n, 3)))


# -- groups -------------------------------------------------------------------
@dataclass(frozen=True)
class Groups:
    """Which groups of equations a linearization has.

    Attributes
    ----------
    pitch : tuple of int
        Indices of the pitch-plane coordinates (theta and the joints' y axes).
    other : tuple of int
        The rest (roll-yaw).
    decoupled : bool
        True when no entry of M, D, G, K or the forcing couples the two sets.
    coupling : str
        The largest coupling entry, in words, when not decoupled.
    """

    pitch: tuple
    other: tuple
    decoupled: bool
    coupling: str

    def names(self, coordinates) -> dict:
        """Group name to its coordinate names."""
        full = tuple(coordinates)
        if not self.decoupled:
            return {"three-axis": full}
        return {"longitudinal": tuple(full[i] for i in self.pitch),
                "lateral": tuple(full[i] for i in self.other), "three-axis": full}


def groups(lin: Linearization, rtol: float = 1e-12) -> Groups:
    """Find whether the pitch-plane coordinates decouple from the others (to rounding)."""
    ay = np.abs(lin.axes[..., 1])
    pitch = tuple(int(i) for i in np.flatnonzero(np.all(ay > 1.0 - 1e-12, axis=0)))
    other = tuple(i for i in range(len(lin.coordinates)) if i not in pitch)
    worst, what = 0.0, ""
    for name, X in (("M", lin.M), ("D", lin.D), ("G", lin.G), ("K", lin.K)):
        scale = np.abs(X).max(axis=(1, 2), keepdims=True)
        scale = np.where(scale == 0, 1.0, scale)
        C = np.abs(X[:, pitch][:, :, other]) / scale[:, :, :1] if pitch and other else np.zeros((1, 1, 1))
        if C.size and C.max() > worst:
            worst = float(C.max())
            d, a, b = np.unravel_index(np.argmax(C), C.shape)
            what = (f"{name}[{lin.coordinates[pitch[a]]}, {lin.coordinates[other[b]]}] = "
                    f"{float(X[d, pitch[a], other[b]].real):.6g}")
    if worst <= rtol:  # the matrices decouple: does the forcing reach roll-yaw?
        for name, f in (("forcing_sin", lin.forcing_sin), ("forcing_cos", lin.forcing_cos)):
            scale = np.abs(lin.M).max(axis=(1, 2))
            if other:
                C = np.abs(f[:, list(other)]) / scale[:, None]
                if C.max() > worst:
                    worst = float(C.max())
                    d, b = np.unravel_index(np.argmax(C), C.shape)
                    what = f"{name}[{lin.coordinates[other[b]]}] = {float(f[d, other[b]].real):.6g}"
    decoupled = bool(pitch) and bool(other) and worst <= rtol
    return Groups(pitch, other, decoupled, what)


# -- symmetry -----------------------------------------------------------------
def symmetry_map(spacecraft: Spacecraft, params: Mapping[str, np.ndarray]):
    """The half turn about y that swaps mirror-image appendages, as a signed permutation.

    Returns
    -------
    list of (int, float) or None
        For each coordinate j, (j', sign): the half turn maps a rotation of j
        to ``sign`` times a rotation of j'. None where the spacecraft has no
        such symmetry for these designs (the mass distribution, the hinges, the
        axes, dampers and springs are all compared numerically).
    """
    cc = RotationTree(spacecraft)
    p, N, dtype = cc.batch(params)
    m, cen, I, hinge = cc.mass_properties(p, N, dtype)
    c, k = cc.joint_values(p, N, dtype)
    Ry = np.diag([-1.0, 1.0, -1.0])
    origin = np.zeros((N, cc.B, 3))
    for b in range(1, cc.B):
        origin[:, b] = origin[:, cc.parent[b]] + hinge[:, b]
    x = origin + cen
    scale = 1.0 + np.abs(x).max() + np.abs(I).max()

    def same(a, b):
        return np.allclose(a, b, rtol=0, atol=1e-12 * scale)

    image = {}
    for b in range(cc.B):
        match = None
        for b2 in range(cc.B):
            if (cc.parent[b] is None) != (cc.parent[b2] is None):
                continue
            if cc.parent[b] is not None and image.get(cc.parent[b], -1) != cc.parent[b2]:
                continue
            if len(cc.body_rots[b]) != len(cc.body_rots[b2]):
                continue
            if not (same(m[:, b], m[:, b2]) and same(origin[:, b] @ Ry, origin[:, b2])
                    and same(x[:, b] @ Ry, x[:, b2]) and same(Ry @ I[:, b] @ Ry, I[:, b2])):
                continue
            match = b2
            break
        if match is None:
            return None
        image[b] = match
    out = [None] * cc.n
    for b, b2 in image.items():
        for r, r2 in zip(cc.body_rots[b], cc.body_rots[b2]):
            ur, ur2 = Ry @ cc.rot_axis[r], cc.rot_axis[r2]
            if np.allclose(ur, ur2, atol=1e-12):
                s = 1.0
            elif np.allclose(ur, -ur2, atol=1e-12):
                s = -1.0
            else:
                return None
            j, j2 = cc.rot_coord[r], cc.rot_coord[r2]
            if not (same(c[:, j], c[:, j2]) and same(k[:, j], k[:, j2])):
                return None
            out[j] = (int(j2), s)
    return out


def _blocks(symmap, idx: tuple, coords: tuple, hub: set) -> tuple:
    """The even and odd subspaces of a group (indices ``idx`` of the full coordinates)."""
    if symmap is None:
        return ()
    pos = {j: a for a, j in enumerate(idx)}
    even, odd, done = [], [], set()
    for j in idx:
        if j in done:
            continue
        j2, s = symmap[j]
        if j2 not in pos:
            return ()
        done |= {j, j2}
        e = np.zeros(len(idx))
        o = np.zeros(len(idx))
        if j2 == j:
            (even if s > 0 else odd).append((np.eye(len(idx))[pos[j]], {j}))
            continue
        e[pos[j]], e[pos[j2]] = 1.0, s
        o[pos[j]], o[pos[j2]] = 1.0, -s
        even.append((e, {j, j2}))
        odd.append((o, {j, j2}))
    if not even or not odd:
        return ()  # one block is the whole group: no split
    out = []
    hub_in = [any(js & hub for _, js in part) for part in (even, odd)]
    for part, has_hub in zip((even, odd), hub_in):
        if not part:
            continue
        if hub_in[0] and hub_in[1]:
            name = "even" if part is even else "odd"
        else:
            name = "antisymmetric" if has_hub else "symmetric"
        out.append(Block(name, np.stack([v for v, _ in part], -1)))
    out.sort(key=lambda b: b.symmetry != "antisymmetric")
    return tuple(out)


_PERMS: dict = {}


def _verify_symmetry(symmap, idx, *mats) -> bool:
    """True if the signed permutation leaves every matrix invariant for every design (to rounding).

    ``mats`` are entry-major, shape (m*m, N) (the generated code's layout) or
    design-major (N, m, m).
    """
    key = (tuple(symmap), tuple(idx))
    if key not in _PERMS:
        pos = {j: a for a, j in enumerate(idx)}
        m = len(idx)
        perm = np.array([pos[symmap[j][0]] for j in idx])
        sign = np.array([symmap[j][1] for j in idx])
        flat = (perm[:, None] * m + perm[None, :]).ravel()
        S = (sign[:, None] * sign[None, :]).ravel()
        moved = np.flatnonzero((flat != np.arange(m * m)) | (S != 1.0))
        _PERMS[key] = (flat, S, moved)
    flat, S, moved = _PERMS[key]
    if not moved.size:
        return True
    for X in mats:
        Xe = X if X.ndim == 2 else X.reshape(X.shape[0], -1).T
        own = Xe[moved]
        scale = np.abs(own).max(axis=0)
        err = np.abs(Xe[flat[moved]] * S[moved][:, None] - own).max(axis=0)
        if (err > 1e-12 * np.where(scale == 0, 1.0, scale)).any():
            return False
    return True


def _sample(params: Mapping[str, np.ndarray]) -> dict:
    """The first and last design: where the symmetry of the geometry is checked."""
    out = {}
    for k, v in params.items():
        a = np.atleast_1d(np.asarray(v))
        out[k] = a[[0, -1]] if a.shape[0] > 1 else a
    return out


_HUB = {0, 1, 2}  # the root's coordinates phi, theta, psi


def _system(lm: LinearModel, symmap, name: str, idx, M, DG, K, F, check=None,
            verified: bool = False) -> SecondOrderSystem:
    """One SecondOrderSystem of coordinates ``idx``, with its mirror blocks where they hold.

    ``F`` (complex, N x m) is kept only where it is not zero to rounding. The
    blocks (cached per model) are kept unless ``verified`` is False and the
    matrices (``check``, default M, DG, K) fail :func:`_verify_symmetry`.
    """
    coords = tuple(lm.coordinates[i] for i in idx)
    forcing = None
    if F is not None:
        scale = np.abs(np.einsum("nii->n", M))
        forcing = np.ascontiguousarray(F) if (np.abs(F) > 1e-12 * scale[:, None]).any() else None
    bkey = (tuple(idx), coords)
    if bkey not in lm._blocks_cache:
        lm._blocks_cache[bkey] = _blocks(symmap, tuple(idx), coords, _HUB)
    blocks = lm._blocks_cache[bkey]
    if blocks and not verified and not _verify_symmetry(symmap, tuple(idx), *(check or (M, DG, K))):
        blocks = ()
    return SecondOrderSystem(name, coords, M, DG, K, forcing, blocks)


def _generated_system(lm: LinearModel, symmap, name: str, idx: tuple, arrays: dict, N: int):
    """The system of one structurally decoupled group through the generated code, at q = 0.

    None where q = 0 is not an equilibrium of some design (the caller trims
    through the full linearization instead).
    """
    equilibrium, split = lm.identities(idx)
    unforced = lm.unforced(idx)
    g = lm.evaluate(arrays, N, idx, lean=equilibrium and unforced)
    if not equilibrium:
        scale = np.abs(np.einsum("nii->n", g["M"]))
        if (np.abs(g["grad"]).max(axis=1) > 1e-12 * scale).any():
            return None
    DG = g["G"].copy()
    m = len(idx)
    DG[:, np.arange(m), np.arange(m)] += g["c"]
    check = None
    if not split:
        em = g["entry_major"]
        cd = np.zeros((m * m, N), DG.dtype)  # the dampers, a diagonal
        cd[np.arange(m) * (m + 1)] = g["c"].T
        check = (em["M"], em["G"], em["K"], cd)
    F = None if unforced else 2.0 * g["fy"] - 1j * g["Qg"]
    return _system(lm, symmap, name, idx, g["M"], DG, g["K"], F, check=check, verified=split)


def _generated_systems(lm: LinearModel, symmap, group: str, arrays: dict, N: int):
    """The systems of ``group`` of a structurally decoupled model, or None to linearize in full."""
    want = {"longitudinal": ("longitudinal",), "lateral": ("lateral",),
            "three-axis": ("longitudinal", "lateral")}[group]
    out = []
    for name in want:
        s = _generated_system(lm, symmap, name, lm.pitch if name == "longitudinal" else lm.other, arrays, N)
        if s is None:
            return None  # not an equilibrium at q = 0: trim through the full linearization
        out.append(s)
    return tuple(out)


def _linearized_systems(lm: LinearModel, symmap, spacecraft: Spacecraft, group: str,
                        lin: Linearization) -> tuple[SecondOrderSystem, ...]:
    """The systems of ``group`` cut from a full linearization (its groups found numerically).

    Raises :class:`GroupError` for ``longitudinal`` or ``lateral`` when the
    pitch plane couples with roll-yaw.
    """
    gr = groups(lin)
    if not gr.decoupled and group != "three-axis":
        why = gr.coupling or "the spacecraft has no pitch-plane coordinates apart from the others"
        raise GroupError(f"{spacecraft.name}: the {group} group does not exist: {why} couples pitch and "
                         "roll-yaw; valid: three-axis")
    DG = lin.D + lin.G
    F = lin.forcing_sin + 1j * lin.forcing_cos

    def sub(name, idx):
        idx = list(idx)
        sl = np.ix_(range(lin.M.shape[0]), idx, idx)
        return _system(lm, symmap, name, idx, np.ascontiguousarray(lin.M[sl]), np.ascontiguousarray(DG[sl]),
                       np.ascontiguousarray(lin.K[sl]), F[:, idx])

    if gr.decoupled:
        lon, lat = sub("longitudinal", gr.pitch), sub("lateral", gr.other)
        return {"longitudinal": (lon,), "lateral": (lat,), "three-axis": (lon, lat)}[group]
    theta = lin.coordinates.index("theta")
    order = [theta] + [i for i in range(len(lin.coordinates)) if i != theta]
    return (sub("three-axis", order),)


def systems(spacecraft: Spacecraft, group: str, params: Mapping[str, np.ndarray],
            lin: Linearization | None = None) -> tuple[SecondOrderSystem, ...]:
    """The SecondOrderSystems a group evaluates: one, or both for a decoupled ``"three-axis"``.

    Parameters
    ----------
    spacecraft : Spacecraft
    group : {"longitudinal", "lateral", "three-axis"}
    params : mapping of str to ndarray, shape (N,)
    lin : Linearization, optional
        Reuse a linearization of these designs.

    Raises
    ------
    GroupError
        For ``longitudinal`` or ``lateral`` when the pitch plane couples with
        roll-yaw, naming the entry that couples them.
    """
    if group not in GROUP_NAMES:
        raise GroupError(f"unknown group '{group}'; valid: {', '.join(GROUP_NAMES)}")
    lm = linear_model(spacecraft)
    arrays = {k: np.atleast_1d(np.asarray(v)) for k, v in params.items()}
    N = max((a.shape[0] for a in arrays.values()), default=1)  # no keys: one design
    arrays = {k: np.broadcast_to(a, (N,)) for k, a in arrays.items()}
    symmap = lm.symmetry_candidate()
    if lin is None and lm.structurally_decoupled:
        out = _generated_systems(lm, symmap, group, arrays, N)
        if out is not None:
            return out
    lin = linearize(spacecraft, arrays) if lin is None else lin
    return _linearized_systems(lm, symmap, spacecraft, group, lin)


def design_batch(spacecraft: Spacecraft, design: Mapping[str, object], index_offset: int = 0, *,
                 check_ranges: bool = True) -> tuple[dict, int]:
    """Validate a design of a description and broadcast it to (N,) arrays.

    Parameters
    ----------
    spacecraft : Spacecraft
    design : mapping of str to float or (N,) array
        Every design key of the description (its ``[parameters]``).
    index_offset : int
        Index of the first design in the messages' ``(design i)``.
    check_ranges : bool
        False skips the ranges and the moments' triangle inequality (a finite
        difference's stencil across a bound: the equations are analytic there).

    Returns
    -------
    params : dict of str to ndarray, shape (N,)
    n : int

    Raises
    ------
    DesignError
        For an unknown or missing key, a non-number, a value outside the
        key's range (named, with the valid range), or a solid part whose
        principal moments break the triangle inequality (each at most the sum
        of the other two: a rigid body's moments).
    """
    from ..errors import DesignError
    from .params import suggest

    keys = spacecraft.keys
    table = spacecraft.parameters
    for k in design:
        if k not in table:
            raise DesignError(f"unknown design key '{k}'{suggest(k, keys)} for {spacecraft.name}; valid: {', '.join(keys) or 'none (no [parameters] table)'}")
    missing = [k for k in keys if k not in design]
    if missing:
        raise DesignError(f"design is missing key(s): {', '.join(missing)}")
    arrays = {}
    for k in keys:
        try:
            arrays[k] = np.asarray(design[k], dtype=float)
        except (TypeError, ValueError):
            raise DesignError(f"{k} = {design[k]!r} is not a number; valid: {table[k].range_text}") from None
        if arrays[k].ndim > 1:
            raise DesignError(f"{k} must be a scalar or a 1-D array, got shape {arrays[k].shape}")
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrays.values()))
    except ValueError:
        lens = {k: a.shape[0] for k, a in arrays.items() if a.ndim == 1}
        raise DesignError(f"design arrays have different lengths: {lens}") from None
    n = shape[0] if shape else 1
    out = {k: np.broadcast_to(a, (n,)).astype(float) for k, a in arrays.items()}
    if not check_ranges:
        return out, n
    for k, p in table.items():
        bad = ~p.ok(out[k])
        if bad.any():
            i = int(np.argmax(bad))
            row = f" (design {i + index_offset})" if n > 1 or index_offset else ""
            v = float(out[k][i])
            raise DesignError(f"{k} = {'nan' if v != v else repr(v)}{row} is out of range; valid: {p.range_text}")
    for where, names, mom in _solid_moments(spacecraft):
        a, b, c = (np.broadcast_to(evaluate_expr(e, out), (n,)) for e in mom)
        tol = 1e-12 * (a + b + c)
        bad = (a > b + c + tol) | (b > a + c + tol) | (c > a + b + tol)
        if bad.any():
            i = int(np.argmax(bad))
            row = f" (design {i + index_offset})" if n > 1 or index_offset else ""
            if names is not None:
                what = ", ".join(f"{k} = {float(x[i]):g}" for k, x in zip(names, (a, b, c)))
                raise DesignError(f"{where} inertias {what}{row} are not physical; "
                                  "valid: each at most the sum of the other two")
            raise DesignError(f"{where} inertia ({float(a[i]):g}, {float(b[i]):g}, {float(c[i]):g}){row} is not "
                              "physical; valid: each principal moment at most the sum of the other two")
    return out, n


def physical_rows(spacecraft: Spacecraft, params: Mapping[str, np.ndarray]) -> np.ndarray:
    """(N,) bool: the designs that :func:`design_batch` accepts (each key in range, every solid's moments
    each at most the sum of the other two), for a scan that must stop at the physical limits.

    Parameters
    ----------
    spacecraft : Spacecraft
    params : mapping of str to ndarray, shape (N,)
        Every design key.
    """
    out, n = design_batch(spacecraft, params, check_ranges=False)
    ok = np.ones(n, dtype=bool)
    for k, p in spacecraft.parameters.items():
        ok &= np.asarray(p.ok(out[k]), dtype=bool)
    with np.errstate(invalid="ignore"):
        for _, _, mom in _solid_moments(spacecraft):
            a, b, c = (np.broadcast_to(evaluate_expr(e, out), (n,)) for e in mom)
            tol = 1e-12 * (a + b + c)
            ok &= ~((a > b + c + tol) | (b > a + c + tol) | (c > a + b + tol))
    return ok


def inertia_keys(spacecraft: Spacecraft) -> list[tuple[str, str, str]]:
    """The design keys that are a solid part's three principal moments (the paper's A_b0, B_b0, C_b0)."""
    return [names for _, names, _ in _solid_moments(spacecraft) if names is not None]


def _solid_moments(spacecraft: Spacecraft) -> list:
    """(where, names or None, moments) of every solid part whose principal moments depend on the design."""
    from .description import derived

    def build(sc):
        found = []
        for body in sc.bodies:
            solids = [p for p in body.parts if p.kind == "solid"]
            for j, part in enumerate(solids):
                mom = tuple(part.inertia)
                if not any(isinstance(e, tuple) for e in mom):
                    continue  # constant moments: checked when the file was loaded
                names = tuple(e[1] for e in mom) if all(isinstance(e, tuple) and e[0] == "name" for e in mom) else None
                where = body.name if names is not None else f"body '{body.name}' solid part {j}"
                found.append((where, names, mom))
        return found

    return derived(spacecraft, "solid moments", build)


def matrix_derivatives(spacecraft: Spacecraft, params: Mapping[str, np.ndarray], key: str,
                       h: float = 1e-30) -> dict:
    """d/d(key) of M, D + G, K and the forcing at q = 0, exact to rounding (complex step).

    The generated code is analytic in the parameters, so
    dX/dp = Im X(p + i h) / h with no truncation error for h = 1e-30 (for the
    optimizers' sensitivities, docs/spacecraft.md).

    Parameters
    ----------
    spacecraft : Spacecraft
    params : mapping of str to ndarray, shape (N,)
        Every design key of the description.
    key : str
        The design key to differentiate with respect to.
    h : float
        The imaginary step.

    Returns
    -------
    dict
        ``M``, ``DG`` (damping plus gyroscopic), ``K`` (N, n, n) and
        ``forcing_sin``, ``forcing_cos`` (N, n), over every coordinate.
    """
    lm = linear_model(spacecraft)
    arrays = {k: np.atleast_1d(np.asarray(v, dtype=complex)) for k, v in params.items()}
    N = max((a.shape[0] for a in arrays.values()), default=1)  # no keys: one design
    arrays = {k: np.broadcast_to(a, (N,)).copy() for k, a in arrays.items()}
    arrays[key] = arrays[key] + 1j * h
    g = lm.evaluate(arrays, N)
    n = lm.n
    DG = g["G"].copy()
    DG[:, np.arange(n), np.arange(n)] += g["c"]
    return {"M": g["M"].imag / h, "DG": DG.imag / h, "K": g["K"].imag / h,
            "forcing_sin": 2.0 * g["fy"].imag / h, "forcing_cos": -g["Qg"].imag / h}
