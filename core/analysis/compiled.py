"""Compiled nonlinear equations and integrator (numba), for any spacecraft description.

The same equations as :class:`ggopt.core.spacecraft.multibody.NonlinearEquations`
(docs/model.md section 8; the numpy code there is the reference), written
once as straight-line loops over one design and compiled by numba
(``@njit(cache=True)``): the spacecraft tree enters as arrays (parents,
rotation axes, their coordinates and bodies, the paths from the hub) and
the design as arrays (masses, mass centres, central inertias, hinge points,
dampers, springs), so one compiled set serves every description and
numba's own cache keeps it on disk between runs.

Products, per design (loops over designs for a batch):

- the right-hand side x' = f(gamma, x) of the first-order state equations
  in true anomaly, x = (q, q') of the free coordinates (the others locked at
  zero, as :class:`ggopt.core.analysis.simulate.RestrictedEquations`);
- its exact Jacobian: in the angles by the complex step, the same kernel run on
  complex128, J[:, j] = Im f(x + i h e_j) / h with h = 1e-30 (exact to rounding: no
  subtraction, Squire and Trapp 1998); in the rates by central differences of the
  forces, exact because they are quadratic in the rates (:func:`_jac1`);
- DOP853 (Hairer, Norsett and Wanner, Solving ODEs I, sec. II.5; the
  algorithm, coefficients, error norm and step control of
  :class:`scipy.integrate.DOP853`), with its 7th-order dense output at
  requested anomalies and a terminal event (an angle reaching its tumbling
  limit) located by bisection on the dense output; the same integrator on
  the variational equations x' = f, Phi' = J Phi for the monodromy matrix.

When numba is missing or fails to import, :data:`AVAILABLE` is False and
callers use the numpy path; :func:`use` switches the compiled path off (or
on again) for comparisons. The module raises no error of its own there.
"""

from __future__ import annotations

import numpy as np

__all__ = ["AVAILABLE", "REASON", "enabled", "use", "Tree", "tree_of", "pack_design", "rhs", "jacobian",
           "integrate", "shoot"]

try:  # pragma: no cover - which branch runs depends on the machine
    from numba import njit
    from numba.extending import register_jitable

    def jitable(*args, **options):
        """numba's ``register_jitable`` without a Python or C entry of the part's own (see the note below).

        Used bare (``@jitable``) or with numba's jit options (``@jitable(pipeline_class=...)``).
        """
        options.setdefault("no_cpython_wrapper", True)
        options.setdefault("no_cfunc_wrapper", True)
        wrap = register_jitable(**options)
        return wrap(*args) if args else wrap

    AVAILABLE = True
    REASON = ""
except Exception as exc:  # ImportError, or a numba that does not match numpy  # pragma: no cover
    AVAILABLE = False
    REASON = f"{type(exc).__name__}: {exc}"

    def njit(*args, **kwargs):
        if len(args) == 1 and callable(args[0]):
            return args[0]
        return lambda f: f

    jitable = njit

#: Inlined into the caller by numba before typing (no compiled unit of its own), see the note below.
_inline = njit(inline="always")

_STATE = {"on": AVAILABLE}


def enabled() -> bool:
    """True when the compiled path is used (numba imported and not switched off by :func:`use`)."""
    return _STATE["on"]


def use(on: bool) -> bool:
    """Switch the compiled path on or off (off: the numpy reference path); returns the previous setting.

    Parameters
    ----------
    on : bool
        True to use the compiled kernels (only if numba is available).
    """
    prev = _STATE["on"]
    _STATE["on"] = bool(on) and AVAILABLE
    return prev


# How the kernels' parts are compiled (what a cold numba cache costs; the machine code of the equations and of
# the step loop is the same either way, and so are the numbers, bit for bit):
# - A ``jitable`` part (numba's register_jitable) is compiled as a unit of its own, and LLVM optimizes and
#   emits every unit together with all the units it calls: a part n calls below the entry is optimized and
#   emitted n times. So the glue between the entry and the equations (:func:`_mass_forces`, :func:`_rhs1`,
#   :func:`_jac1`, :func:`_dop853`) is ``_inline``: numba copies it into its one caller before typing.
#   Three levels remain: the equations' parts, :func:`_aug_rhs`, :func:`_kernel`.
# - numba compiles a part again for each caller's compile flags, and the entry's flags are not a part's:
#   :func:`_kernel`'s right-hand side and Jacobian go through :func:`_aug_rhs` as the integrator's do,
#   so that each is compiled once, not once for the entry and once for the integrator.
# - A part gets no Python or C entry of its own (``jitable``'s no_cpython_wrapper, no_cfunc_wrapper):
#   nothing calls it from Python, and unboxing its tuples of arrays is a large function to compile.
# - The one entry, :func:`_kernel`, not one per operation: each entry repeats all of this.
# Cold compile of _kernel, CPU, interleaved with the previous layout: see the commit that made it.


def _arg(a, dtype=float):
    """``a`` as a C-contiguous, aligned, writable array of ``dtype``: a copy only when it is not one already.

    numba types a read-only array (a broadcast view, an (N,) ``e`` passed through ``np.broadcast_to``) apart
    from a writable one, and compiles a kernel again for each combination a caller happens to pass (each
    about 15-40 s of CPU on a cold cache); at the kernels' boundary every array argument has one type.
    The values are the same.
    """
    return np.require(a, dtype, ("C", "A", "W"))


# -- the equations, one design --------------------------------------------------------

@jitable
def _mat3(A, B, out):
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@jitable
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@_inline
def _mass_forces(gamma, q, qd, e, tree, design, M, F):
    """M(q) and the forces of M q'' = forces (NonlinearEquations.forces), full coordinates, one design.

    With radiation (rods in the tree's radiation arrays, a nonzero strength in the design's
    ``srp``) the generalized radiation forces of SolarEquations are added (docs/solar.md section 6).
    """
    kin = _kinematics(q, tree, design, M)
    _forces(gamma, q, qd, e, tree, design, kin, M, F)


@jitable
def _kinematics(q, tree, design, M):
    """The positions, orientations, Jacobians and the mass matrix M(q) (in place) of one design.

    They depend on q alone (not on q' or the anomaly), so the complex step in a rate q'_j reuses
    the real ones (:func:`_jac1`). Returns (R, o, u, x, Iw, Jx, Jw, Jr, (cc0, cc1, cc2)).
    """
    parent, axis, rcoord, rbody, r0, r1, path, plen, rod_body, rod_c, hub = tree
    m, cen, Ib, hinge, cd, ks, rodA, rodB, srp = design
    B = parent.shape[0]
    nr = axis.shape[0]
    n = q.shape[0]
    dt = q.dtype
    R = np.zeros((B, 3, 3), dt)
    o = np.zeros((B, 3), dt)
    u = np.zeros((nr, 3), dt)
    x = np.zeros((B, 3), dt)
    Iw = np.zeros((B, 3, 3), dt)
    Rc = np.zeros((3, 3), dt)
    T = np.zeros((3, 3), dt)
    Rot = np.zeros((3, 3), float)
    A = np.zeros((3, 3), float)
    AA = np.zeros((3, 3), float)
    Rt = np.zeros((3, 3), dt)
    for k in range(B):
        pk = parent[k]
        if pk < 0:
            for i in range(3):
                for j in range(3):
                    Rc[i, j] = 1.0 if i == j else 0.0
        else:
            for i in range(3):
                for j in range(3):
                    Rc[i, j] = R[pk, i, j]
            for i in range(3):
                o[k, i] = o[pk, i] + (Rc[i, 0] * hinge[k, 0] + Rc[i, 1] * hinge[k, 1] + Rc[i, 2] * hinge[k, 2])
        for r in range(r0[k], r1[k]):
            a0, a1, a2 = axis[r, 0], axis[r, 1], axis[r, 2]
            for i in range(3):
                u[r, i] = Rc[i, 0] * a0 + Rc[i, 1] * a1 + Rc[i, 2] * a2
            A[0, 0], A[0, 1], A[0, 2] = 0.0, -a2, a1
            A[1, 0], A[1, 1], A[1, 2] = a2, 0.0, -a0
            A[2, 0], A[2, 1], A[2, 2] = -a1, a0, 0.0
            _mat3(A, A, AA)
            ang = q[rcoord[r]]
            s = np.sin(ang)
            c = np.cos(ang)
            for i in range(3):
                for j in range(3):
                    Rt[i, j] = (1.0 if i == j else 0.0) + s * A[i, j] + (1.0 - c) * AA[i, j]
            _mat3(Rc, Rt, T)
            for i in range(3):
                for j in range(3):
                    Rc[i, j] = T[i, j]
        for i in range(3):
            for j in range(3):
                R[k, i, j] = Rc[i, j]
    mt = 0.0
    cc0 = 0.0 * q[0]
    cc1 = cc0
    cc2 = cc0
    for k in range(B):
        for i in range(3):
            x[k, i] = o[k, i] + (R[k, i, 0] * cen[k, 0] + R[k, i, 1] * cen[k, 1] + R[k, i, 2] * cen[k, 2])
        mt += m[k]
        cc0 += m[k] * x[k, 0]
        cc1 += m[k] * x[k, 1]
        cc2 += m[k] * x[k, 2]
        # Iw = R Ib R^T
        for i in range(3):
            for j in range(3):
                T[i, j] = R[k, i, 0] * Ib[k, 0, j] + R[k, i, 1] * Ib[k, 1, j] + R[k, i, 2] * Ib[k, 2, j]
        for i in range(3):
            for j in range(3):
                Iw[k, i, j] = T[i, 0] * R[k, j, 0] + T[i, 1] * R[k, j, 1] + T[i, 2] * R[k, j, 2]
    cc0 /= mt
    cc1 /= mt
    cc2 /= mt
    Jx = np.zeros((B, 3, n), dt)
    Jw = np.zeros((B, 3, n), dt)
    for k in range(B):
        for p in range(plen[k]):
            r = path[k, p]
            j = rcoord[r]
            b = rbody[r]
            for i in range(3):
                Jw[k, i, j] = u[r, i]
            c0, c1, c2 = _cross(u[r, 0], u[r, 1], u[r, 2], x[k, 0] - o[b, 0], x[k, 1] - o[b, 1], x[k, 2] - o[b, 2])
            Jx[k, 0, j] = c0
            Jx[k, 1, j] = c1
            Jx[k, 2, j] = c2
    Jr = np.zeros((B, 3, n), dt)
    for i in range(3):
        for j in range(n):
            s = 0.0 * q[0]
            for k in range(B):
                s += m[k] * Jx[k, i, j]
            s /= mt
            for k in range(B):
                Jr[k, i, j] = Jx[k, i, j] - s
    # the mass matrix
    for l in range(n):
        for mm in range(n):
            M[l, mm] = 0.0
    for k in range(B):
        for l in range(n):
            for mm in range(l, n):
                s = 0.0 * q[0]
                for i in range(3):
                    s += m[k] * Jr[k, i, l] * Jr[k, i, mm]
                    t = 0.0 * q[0]
                    for j in range(3):
                        t += Iw[k, i, j] * Jw[k, j, mm]
                    s += Jw[k, i, l] * t
                M[l, mm] += s
    for l in range(n):
        for mm in range(l):
            M[l, mm] = M[mm, l]
    return R, o, u, x, Iw, Jx, Jw, Jr, (cc0, cc1, cc2)


@jitable
def _forces(gamma, q, qd, e, tree, design, kin, M, F):
    """The forces of M q'' = forces (in gamma) of one design, from its :func:`_kinematics` ``kin``.

    The work arrays take q''s dtype (complex in a complex step in a rate, with real kinematics).
    """
    parent, axis, rcoord, rbody, r0, r1, path, plen, rod_body, rod_c, hub = tree
    m, cen, Ib, hinge, cd, ks, rodA, rodB, srp = design
    R, o, u, x, Iw, Jx, Jw, Jr, cc = kin
    cc0, cc1, cc2 = cc
    B = parent.shape[0]
    nr = axis.shape[0]
    n = q.shape[0]
    dt = qd.dtype
    # the forces in tau = omega_0 t (Kane's equations), then in gamma
    ec = 1.0 + e * np.cos(gamma)
    nu = ec * ec
    nup = -2.0 * e * np.sin(gamma) * ec
    n2 = ec * ec * ec
    qdt = nu * qd
    w = np.zeros((B, 3), dt)
    v = np.zeros((B, 3), dt)
    for k in range(B):
        for i in range(3):
            sw = 0.0 * qd[0]
            sv = 0.0 * qd[0]
            for j in range(n):
                sw += Jw[k, i, j] * qdt[j]
                sv += Jx[k, i, j] * qdt[j]
            w[k, i] = sw
            v[k, i] = sv
    qdr = np.zeros(nr, dt)
    uq = np.zeros((nr, 3), dt)
    for r in range(nr):
        qdr[r] = qdt[rcoord[r]]
        for i in range(3):
            uq[r, i] = u[r, i] * qdr[r]
    du = np.zeros((nr, 3), dt)
    for r in range(nr):
        b = rbody[r]
        p0 = 0.0 * qd[0]
        p1 = p0
        p2 = p0
        for p in range(plen[b]):
            s_ = path[b, p]
            if s_ < r:
                p0 += uq[s_, 0]
                p1 += uq[s_, 1]
                p2 += uq[s_, 2]
        c0, c1, c2 = _cross(p0, p1, p2, u[r, 0], u[r, 1], u[r, 2])
        du[r, 0] = c0
        du[r, 1] = c1
        du[r, 2] = c2
    vo = np.zeros((B, 3), dt)
    for b in range(1, B):
        pb = parent[b]
        for p in range(plen[pb]):
            r = path[pb, p]
            rb = rbody[r]
            c0, c1, c2 = _cross(uq[r, 0], uq[r, 1], uq[r, 2], o[b, 0] - o[rb, 0], o[b, 1] - o[rb, 1],
                                o[b, 2] - o[rb, 2])
            vo[b, 0] += c0
            vo[b, 1] += c1
            vo[b, 2] += c2
    Om = -nu
    Omd = -(nu * nup)
    for l in range(n):
        F[l] = 0.0
    for b in range(B):
        bw0 = 0.0 * qd[0]
        bw1 = bw0
        bw2 = bw0
        bx0 = bw0
        bx1 = bw0
        bx2 = bw0
        for p in range(plen[b]):
            r = path[b, p]
            rb = rbody[r]
            bw0 += du[r, 0] * qdr[r]
            bw1 += du[r, 1] * qdr[r]
            bw2 += du[r, 2] * qdr[r]
            c0, c1, c2 = _cross(du[r, 0], du[r, 1], du[r, 2], x[b, 0] - o[rb, 0], x[b, 1] - o[rb, 1],
                                x[b, 2] - o[rb, 2])
            d0, d1, d2 = _cross(u[r, 0], u[r, 1], u[r, 2], v[b, 0] - vo[rb, 0], v[b, 1] - vo[rb, 1],
                                v[b, 2] - vo[rb, 2])
            bx0 += (c0 + d0) * qdr[r]
            bx1 += (c1 + d1) * qdr[r]
            bx2 += (c2 + d2) * qdr[r]
        rr0 = x[b, 0] - cc0
        rr1 = x[b, 1] - cc1
        rr2 = x[b, 2] - cc2
        # Om = (0, Om, 0): Om x a = (Om a2, 0, -Om a0)
        g0 = n2 * (-rr0)
        g1 = n2 * (-rr1)
        g2 = n2 * (3.0 * rr2 - rr2)
        ov0, ov2 = Om * v[b, 2], -Om * v[b, 0]
        oor0, oor2 = Om * rr2, -Om * rr0  # Om x r
        oo0, oo2 = Om * oor2, -Om * oor0  # Om x (Om x r)
        odr0, odr2 = Omd * rr2, -Omd * rr0
        l0 = m[b] * (bx0 + 2.0 * ov0 + oo0 + odr0 - g0)
        l1 = m[b] * (bx1 - g1)
        l2 = m[b] * (bx2 + 2.0 * ov2 + oo2 + odr2 - g2)
        wa0, wa1, wa2 = w[b, 0], Om + w[b, 1], w[b, 2]
        ow0, ow2 = Om * w[b, 2], -Om * w[b, 0]
        a0 = bw0 + ow0
        a1 = bw1 + Omd
        a2 = bw2 + ow2
        Ia0 = Iw[b, 0, 0] * wa0 + Iw[b, 0, 1] * wa1 + Iw[b, 0, 2] * wa2
        Ia1 = Iw[b, 1, 0] * wa0 + Iw[b, 1, 1] * wa1 + Iw[b, 1, 2] * wa2
        Ia2 = Iw[b, 2, 0] * wa0 + Iw[b, 2, 1] * wa1 + Iw[b, 2, 2] * wa2
        c0, c1, c2 = _cross(wa0, wa1, wa2, Ia0, Ia1, Ia2)
        # Z x Iz = (-Iz1, Iz0, 0), Iz the third column of Iw
        n0 = (Iw[b, 0, 0] * a0 + Iw[b, 0, 1] * a1 + Iw[b, 0, 2] * a2) + c0 - 3.0 * n2 * (-Iw[b, 1, 2])
        n1 = (Iw[b, 1, 0] * a0 + Iw[b, 1, 1] * a1 + Iw[b, 1, 2] * a2) + c1 - 3.0 * n2 * Iw[b, 0, 2]
        nn2 = (Iw[b, 2, 0] * a0 + Iw[b, 2, 1] * a1 + Iw[b, 2, 2] * a2) + c2
        for l in range(n):
            F[l] -= (Jr[b, 0, l] * l0 + Jr[b, 1, l] * l1 + Jr[b, 2, l] * l2
                     + Jw[b, 0, l] * n0 + Jw[b, 1, l] * n1 + Jw[b, 2, l] * nn2)
    for l in range(n):
        F[l] = F[l] - cd[l] * qdt[l] - ks[l] * q[l]
    if srp[0] != 0.0 and (rod_body.shape[0] > 0 or hub[0] > 0.0):
        _radiation(gamma, q, srp, rod_body, rod_c, hub, rodA, rodB, R, o, u, Jx, Jr, rcoord, rbody, path, plen, F)
    inv = 1.0 / (nu * nu)
    rat = nup / nu
    for l in range(n):
        s = 0.0 * qd[0]
        for j in range(n):
            s += M[l, j] * qd[j]
        F[l] = F[l] * inv - rat * s


@jitable
def _less(a, b):
    """Re a < Re b (the comparisons of the body's shadow on the real part keep the complex step)."""
    return a.real < b.real


@jitable
def _lit_part(pa0, pa1, pa2, d0, d1, d2, c0, c1, c2, radius, s0, s1, s2):
    """(lit fraction, its centroid sigma) of a rod partly in the body's shadow (solar.body_shadow_interval)."""
    w0_, w1_, w2_ = pa0 - c0, pa1 - c1, pa2 - c2
    wn = w0_ * s0 + w1_ * s1 + w2_ * s2
    dn = d0 * s0 + d1 * s1 + d2 * s2
    a0, a1, a2 = w0_ - wn * s0, w1_ - wn * s1, w2_ - wn * s2
    b0, b1, b2 = d0 - dn * s0, d1 - dn * s1, d2 - dn * s2
    A = b0 * b0 + b1 * b1 + b2 * b2
    B = 2.0 * (a0 * b0 + a1 * b1 + a2 * b2)
    C = a0 * a0 + a1 * a1 + a2 * a2 - radius * radius
    zero = 0.0 * A
    inf = zero + np.inf
    par = A.real <= 1e-24
    disc = B * B - 4.0 * A * C
    if par:
        c_lo = -inf if _less(C, zero) else inf
        c_hi = inf if _less(C, zero) else -inf
    else:
        root = np.sqrt(disc) if disc.real > 0 else zero + 1.0
        c_lo = (-B - root) / (2.0 * A)
        c_hi = (-B + root) / (2.0 * A)
        if disc.real <= 0:
            c_hi = -inf
    if dn.real == 0:
        b_lo = -inf if _less(wn, zero) else inf
        b_hi = inf
    else:
        cut = -wn / dn
        b_lo = cut if dn.real < 0 else -inf
        b_hi = cut if dn.real > 0 else inf
    lo = b_lo if _less(c_lo, b_lo) else c_lo
    lo = zero if _less(lo, zero) else lo
    hi = c_hi if _less(c_hi, b_hi) else b_hi
    hi = hi if _less(hi, zero + 1.0) else zero + 1.0
    if not hi.real > lo.real:
        lo = zero
        hi = zero
    f = 1.0 - (hi - lo)
    if f.real <= 1e-12:
        return zero, zero + 0.5
    return f, (lo * lo + 1.0 - hi * hi) / (2.0 * f)


@jitable
def _radiation(gamma, q, srp, rod_body, rod_c, hub, rodA, rodB, R, o, u, Jx, Jr, rcoord, rbody, path, plen, F):
    """F += the generalized radiation forces Q (SolarEquations._radiation, docs/solar.md Eq. (6.1))."""
    n = F.shape[0]
    beta = srp[2]
    lam = srp[3] - gamma
    s0 = np.cos(beta) * np.cos(lam)
    s1 = np.sin(beta)
    s2 = np.cos(beta) * np.sin(lam)
    u0, u1, u2 = -s0, -s1, -s2
    lit = 1.0
    if srp[4] > 0 and s2 > 0.0 and srp[1] ** 2 * (1.0 - s2 * s2) < 1.0:
        lit = 0.0
    scale = srp[0] * lit
    if scale == 0.0:
        return
    root = int(hub[2])
    shade = srp[5] > 0 and hub[1] > 0.0
    for rod in range(rod_body.shape[0]):
        diam = rod_c[rod, 0]
        if diam == 0.0:
            continue
        spec = rod_c[rod, 1]
        diff = rod_c[rod, 2]
        k = rod_body[rod]
        A = rodA[rod]
        Bv = rodB[rod]
        pa0 = o[k, 0] + R[k, 0, 0] * A[0] + R[k, 0, 1] * A[1] + R[k, 0, 2] * A[2]
        pa1 = o[k, 1] + R[k, 1, 0] * A[0] + R[k, 1, 1] * A[1] + R[k, 1, 2] * A[2]
        pa2 = o[k, 2] + R[k, 2, 0] * A[0] + R[k, 2, 1] * A[1] + R[k, 2, 2] * A[2]
        pb0 = o[k, 0] + R[k, 0, 0] * Bv[0] + R[k, 0, 1] * Bv[1] + R[k, 0, 2] * Bv[2]
        pb1 = o[k, 1] + R[k, 1, 0] * Bv[0] + R[k, 1, 1] * Bv[1] + R[k, 1, 2] * Bv[2]
        pb2 = o[k, 2] + R[k, 2, 0] * Bv[0] + R[k, 2, 1] * Bv[1] + R[k, 2, 2] * Bv[2]
        d0, d1, d2 = pb0 - pa0, pb1 - pa1, pb2 - pa2
        L = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        t0, t1, t2 = d0 / L, d1 / L, d2 / L
        ut = u0 * t0 + u1 * t1 + u2 * t2
        up0, up1, up2 = u0 - ut * t0, u1 - ut * t1, u2 - ut * t2
        sn = np.sqrt(up0 * up0 + up1 * up1 + up2 * up2 + 1e-300)
        c = scale * diam * L
        f0 = c * ((1.0 - spec) * sn * u0 + (4.0 / 3.0) * spec * sn * up0 + (np.pi / 6.0) * diff * up0)
        f1 = c * ((1.0 - spec) * sn * u1 + (4.0 / 3.0) * spec * sn * up1 + (np.pi / 6.0) * diff * up1)
        f2 = c * ((1.0 - spec) * sn * u2 + (4.0 / 3.0) * spec * sn * up2 + (np.pi / 6.0) * diff * up2)
        m0, m1, m2 = 0.5 * (pa0 + pb0), 0.5 * (pa1 + pb1), 0.5 * (pa2 + pb2)
        if shade:
            fr, sc = _lit_part(pa0, pa1, pa2, d0, d1, d2, o[root, 0], o[root, 1], o[root, 2], hub[1], s0, s1, s2)
            f0, f1, f2 = f0 * fr, f1 * fr, f2 * fr
            m0, m1, m2 = pa0 + sc * d0, pa1 + sc * d1, pa2 + sc * d2
        for l in range(n):  # minus the mass centre's partial velocities
            F[l] -= (f0 * (Jx[0, 0, l] - Jr[0, 0, l]) + f1 * (Jx[0, 1, l] - Jr[0, 1, l])
                     + f2 * (Jx[0, 2, l] - Jr[0, 2, l]))
        for p in range(plen[k]):
            r = path[k, p]
            rb = rbody[r]
            c0, c1, c2 = _cross(u[r, 0], u[r, 1], u[r, 2], m0 - o[rb, 0], m1 - o[rb, 1], m2 - o[rb, 2])
            F[rcoord[r]] += f0 * c0 + f1 * c1 + f2 * c2
    if hub[0] > 0.0:
        h = scale * hub[0]
        for l in range(n):
            F[l] -= h * (u0 * (Jx[0, 0, l] - Jr[0, 0, l]) + u1 * (Jx[0, 1, l] - Jr[0, 1, l])
                         + u2 * (Jx[0, 2, l] - Jr[0, 2, l]))


@_inline
def _rhs1(gamma, X, e, tree, design, free, nfull, out):
    """x' of the free coordinates, one design; X = (q_f, q_f')."""
    nf = free.shape[0]
    dt = X.dtype
    q = np.zeros(nfull, dt)
    qd = np.zeros(nfull, dt)
    for i in range(nf):
        q[free[i]] = X[i]
        qd[free[i]] = X[nf + i]
    M = np.zeros((nfull, nfull), dt)
    F = np.zeros(nfull, dt)
    _mass_forces(gamma, q, qd, e, tree, design, M, F)
    A = np.zeros((nf, nf), dt)
    L = np.zeros((nf, nf), dt)
    y = np.zeros(nf, dt)
    _factor(M, free, A, L)
    for i in range(nf):
        y[i] = F[free[i]]
    _solve(A, L, y)
    for i in range(nf):
        out[i] = X[nf + i]
        out[nf + i] = y[i]


@jitable
def _factor(M, free, A, L):
    """M_ff = L U by Gaussian elimination in place (M is SPD: no pivoting; analytic, so the complex step
    holds): U in A's upper triangle, the multipliers in L's lower."""
    nf = free.shape[0]
    for i in range(nf):
        for j in range(nf):
            A[i, j] = M[free[i], free[j]]
    for kk in range(nf):
        piv = A[kk, kk]
        for i in range(kk + 1, nf):
            f = A[i, kk] / piv
            L[i, kk] = f
            if f != 0:
                for j in range(kk + 1, nf):
                    A[i, j] -= f * A[kk, j]


@jitable
def _solve(A, L, y):
    """y <- M_ff^-1 y from :func:`_factor`'s A and L (the same operations as eliminating y alongside)."""
    nf = y.shape[0]
    for kk in range(nf):
        for i in range(kk + 1, nf):
            if L[i, kk] != 0:
                y[i] -= L[i, kk] * y[kk]
    for i in range(nf - 1, -1, -1):
        s = y[i]
        for j in range(i + 1, nf):
            s -= A[i, j] * y[j]
        y[i] = s / A[i, i]


@jitable
def _design_i(design, i):
    m, cen, Ib, hinge, cd, ks, rodA, rodB, srp = design
    return (m[i], cen[i], Ib[i], hinge[i], cd[i], ks[i], rodA[i], rodB[i], srp[i])


@njit(cache=True)
def _rhs_batch(gamma, X, e, tree, design, free, nfull, out):
    """x' of every design at complex X (the real one goes through :func:`_kernel`)."""
    for i in range(X.shape[0]):
        _rhs1(gamma, X[i], e[i], tree, _design_i(design, i), free, nfull, out[i])


_H = 1e-30
#: The step of the rates' central differences in :func:`_jac1`: the forces are a polynomial of degree 2 in
#: the rates (Kane's equations: velocities linear in q', accelerations' velocity terms quadratic), on
#: which a central difference is exact for any step; 1 (rad per unit anomaly) keeps the rounding at
#: the level of the forces' own.
_HQ = 1.0


@_inline
def _jac1(gamma, x, e, tree, design, free, nfull, f, J):
    """f(x) and J = df/dx, one design: the complex step in the angles, exact central differences in the rates.

    In an angle q_j the whole right-hand side is stepped (complex, h = 1e-30). In a rate q'_j only the
    forces change (:func:`_forces`): the kinematics and M(q) do not depend on the rates, so they are
    computed once and M_ff is factored once; the forces are quadratic in the rates, so the central
    difference (F(q' + e_j) - F(q' - e_j)) / 2 is their exact derivative (to rounding), in real arithmetic.
    """
    m = x.shape[0]
    nf = m // 2
    xc = np.zeros(m, np.complex128)
    oc = np.zeros(m, np.complex128)
    for j in range(nf):
        for i in range(m):
            xc[i] = x[i]
        xc[j] = x[j] + 1j * _H
        _rhs1(gamma, xc, e, tree, design, free, nfull, oc)
        for i in range(m):
            J[i, j] = oc[i].imag / _H
        if j == 0:
            for i in range(m):
                f[i] = oc[i].real
    # the rates: real kinematics and a real factorization of M_ff (as _rhs1's, no pivoting), once
    q = np.zeros(nfull)
    qd = np.zeros(nfull)
    for i in range(nf):
        q[free[i]] = x[i]
    M = np.zeros((nfull, nfull))
    kin = _kinematics(q, tree, design, M)
    A = np.zeros((nf, nf))
    L = np.zeros((nf, nf))
    _factor(M, free, A, L)
    Fp = np.zeros(nfull)
    Fm = np.zeros(nfull)
    y = np.zeros(nf)
    for j in range(nf):
        for i in range(nf):
            qd[free[i]] = x[nf + i]
        qd[free[j]] = x[nf + j] + _HQ
        _forces(gamma, q, qd, e, tree, design, kin, M, Fp)
        qd[free[j]] = x[nf + j] - _HQ
        _forces(gamma, q, qd, e, tree, design, kin, M, Fm)
        for i in range(nf):
            y[i] = Fp[free[i]] - Fm[free[i]]
        _solve(A, L, y)
        for i in range(nf):
            J[i, nf + j] = 1.0 if i == j else 0.0
            J[nf + i, nf + j] = y[i] / (2.0 * _HQ)


# -- DOP853 (scipy.integrate.DOP853's algorithm) ------------------------------------------

def _dop853_tables():
    from scipy.integrate._ivp import dop853_coefficients as c

    ns = c.N_STAGES
    return (_arg(c.A), _arg(c.B), _arg(c.C), _arg(c.E3), _arg(c.E5), _arg(c.D),
            ns, c.N_STAGES_EXTENDED, c.INTERPOLATOR_POWER)


_TAB = None


def _tables():
    global _TAB
    if _TAB is None:
        _TAB = _dop853_tables()
    return _TAB


@jitable
def _aug_rhs(mode, g, y, e, tree, design, free, nfull, out, f, J):
    """mode 0: the state equations into ``out``; mode 1: with the variational equations Phi' = J Phi and tr J;
    mode 2: f and J (:func:`_jac1`) only, ``out`` untouched."""
    m = free.shape[0] * 2
    if mode == 0:
        _rhs1(g, y, e, tree, design, free, nfull, out)
        return
    _jac1(g, y[:m], e, tree, design, free, nfull, f, J)
    if mode == 2:
        return
    for i in range(m):
        out[i] = f[i]
    tr = 0.0
    for i in range(m):
        tr += J[i, i]
        for j in range(m):
            s = 0.0
            for k in range(m):
                s += J[i, k] * y[m + k * m + j]
            out[m + i * m + j] = s
    out[m + m * m] = tr


@jitable
def _norm(v, scale):
    s = 0.0
    for i in range(v.shape[0]):
        s += (v[i] / scale[i]) ** 2
    return np.sqrt(s / v.shape[0])


@jitable
def _dense(F, y_old, t_old, h, t, out):
    xx = (t - t_old) / h
    P = F.shape[0]
    for i in range(out.shape[0]):
        out[i] = 0.0
    for ii in range(P):
        fr = F[P - 1 - ii]
        for i in range(out.shape[0]):
            out[i] += fr[i]
            if ii % 2 == 0:
                out[i] *= xx
            else:
                out[i] *= 1.0 - xx
    for i in range(out.shape[0]):
        out[i] += y_old[i]


@jitable
def _event(y, lim, nf):
    g = np.inf
    for i in range(nf):
        d = lim[i] - abs(y[i])
        if d < g:
            g = d
    return g


@_inline
def _dop853(mode, y0, t0, t_end, t_eval, rtol, atol, lim, use_event, e, tree, design, free, nfull, tabs,
            Y, ev, max_nfev):
    """Integrate one design from t0 to t_end; Y[k] = the state at t_eval[k] (t0 <= t_eval <= t_end).

    The step control covers every component, the variational equations too (as solve_ivp's on the
    augmented system): at an equilibrium the state alone has no error to control the steps by.

    Returns (status, number of samples written, nfev): status 0 at t_end, 1 at the event
    (ev[0] its anomaly, ev[1:] its state), -1 when the step fell below 10 ulp of t, -2 when
    ``max_nfev`` right-hand sides were spent before t_end (a budget, not a verdict).
    """
    A, Bc, C, E3, E5, D, ns, nse, P = tabs
    nf = free.shape[0]
    m = 2 * nf
    size = y0.shape[0]
    f = np.zeros(m)
    J = np.zeros((m, m))
    K = np.zeros((nse, size))
    y = y0.copy()
    ynew = np.zeros(size)
    tmp = np.zeros(size)
    fnew = np.zeros(size)
    scale = np.zeros(size)
    Fd = np.zeros((P, size))
    nfev = 0
    _aug_rhs(mode, t0, y, e, tree, design, free, nfull, K[0], f, J)
    nfev += 1
    # select_initial_step (scipy.integrate._ivp.common)
    for i in range(size):
        scale[i] = atol + abs(y[i]) * rtol
    d0 = _norm(y, scale)
    d1 = _norm(K[0], scale)
    interval = abs(t_end - t0)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, interval)
    for i in range(size):
        tmp[i] = y[i] + h0 * K[0, i]
    _aug_rhs(mode, t0 + h0, tmp, e, tree, design, free, nfull, fnew, f, J)
    nfev += 1
    for i in range(size):
        tmp[i] = fnew[i] - K[0, i]
    d2 = _norm(tmp, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    h_abs = min(100 * h0, h1, interval)
    t = t0
    ke = 0
    T = t_eval.shape[0]
    g_old = _event(y, lim, nf) if use_event else 1.0
    fcur = K[0].copy()
    while t < t_end:
        if nfev >= max_nfev:
            return -2, ke, nfev
        min_step = 10 * abs(np.nextafter(t, np.inf) - t)
        if h_abs < min_step:
            h_abs = min_step
        accepted = False
        rejected = False
        while not accepted:
            if h_abs < min_step:
                return -1, ke, nfev
            h = h_abs
            t_new = t + h
            if t_new - t_end > 0:
                t_new = t_end
            h = t_new - t
            h_abs = abs(h)
            for i in range(size):
                K[0, i] = fcur[i]
            for s in range(1, ns):
                for i in range(size):
                    acc = 0.0
                    for j in range(s):
                        acc += K[j, i] * A[s, j]
                    tmp[i] = y[i] + acc * h
                _aug_rhs(mode, t + C[s] * h, tmp, e, tree, design, free, nfull, K[s], f, J)
                nfev += 1
            for i in range(size):
                acc = 0.0
                for j in range(ns):
                    acc += K[j, i] * Bc[j]
                ynew[i] = y[i] + h * acc
            _aug_rhs(mode, t + h, ynew, e, tree, design, free, nfull, fnew, f, J)
            nfev += 1
            for i in range(size):
                K[ns, i] = fnew[i]
            for i in range(size):
                scale[i] = atol + max(abs(y[i]), abs(ynew[i])) * rtol
            e5 = 0.0
            e3 = 0.0
            for i in range(size):
                a5 = 0.0
                a3 = 0.0
                for j in range(ns + 1):
                    a5 += K[j, i] * E5[j]
                    a3 += K[j, i] * E3[j]
                e5 += (a5 / scale[i]) ** 2
                e3 += (a3 / scale[i]) ** 2
            if e5 == 0 and e3 == 0:
                err = 0.0
            else:
                err = abs(h) * e5 / np.sqrt((e5 + 0.01 * e3) * size)
            if err < 1:
                if err == 0:
                    factor = 10.0
                else:
                    factor = min(10.0, 0.9 * err ** (-1.0 / 8.0))
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                accepted = True
            else:
                h_abs *= max(0.2, 0.9 * err ** (-1.0 / 8.0))
                rejected = True
        t_old = t
        h = t_new - t_old
        # samples and the event need the dense output of this step
        need = ke < T and t_eval[ke] <= t_new
        g_new = 1.0
        if use_event:
            g_new = _event(ynew, lim, nf)
        hit = use_event and g_old >= 0 and g_new <= 0
        if need or hit:
            for s in range(ns + 1, nse):
                for i in range(size):
                    acc = 0.0
                    for j in range(s):
                        acc += K[j, i] * A[s, j]
                    tmp[i] = y[i] + acc * h
                _aug_rhs(mode, t_old + C[s] * h, tmp, e, tree, design, free, nfull, K[s], f, J)
                nfev += 1
            for i in range(size):
                dy = ynew[i] - y[i]
                Fd[0, i] = dy
                Fd[1, i] = h * K[0, i] - dy
                Fd[2, i] = 2 * dy - h * (fnew[i] + K[0, i])
                for r in range(P - 3):
                    acc = 0.0
                    for j in range(nse):
                        acc += D[r, j] * K[j, i]
                    Fd[3 + r, i] = h * acc
        t_stop = t_new
        if hit:
            # bisection on the dense output for g = 0 (g >= 0 at t_old, <= 0 at t_new)
            a_, b_ = t_old, t_new
            for _ in range(200):
                mid = 0.5 * (a_ + b_)
                if mid <= a_ or mid >= b_:
                    break
                _dense(Fd, y, t_old, h, mid, tmp)
                if _event(tmp, lim, nf) > 0:
                    a_ = mid
                else:
                    b_ = mid
            t_stop = b_
            _dense(Fd, y, t_old, h, t_stop, tmp)
            ev[0] = t_stop
            for i in range(size):
                ev[1 + i] = tmp[i]
        while ke < T and t_eval[ke] <= t_stop:
            _dense(Fd, y, t_old, h, t_eval[ke], Y[ke])
            ke += 1
        if hit:
            return 1, ke, nfev
        for i in range(size):
            y[i] = ynew[i]
            fcur[i] = fnew[i]
        t = t_new
        g_old = g_new
    return 0, ke, nfev


@njit(cache=True)
def _kernel(op, gamma, X, f, J, mode, Y0, t0, t_end, t_eval, rtol, atol, lim, use_event, e, tree, design, free,
            nfull, tabs, Y, EV, status, nwritten, nfev, max_nfev):
    """The one compiled entry of the kernels, per design i: op 0 f[i] = x'(gamma, X[i]); op 1 also J[i]
    (:func:`_jac1`; both through :func:`_aug_rhs`, as the integrator's); op 2 :func:`_dop853` from Y0[i] (``mode`` 0 the state, 1 with the
    variational equations) into Y[i], EV[i], status[i], nwritten[i], nfev[i].

    One entry, not one per operation: numba compiles an entry with everything it calls and optimizes and
    emits that whole again for each entry, so three entries cost about twice one on a cold cache. The
    arguments an operation does not use are empty arrays of the same types (:func:`_call`).
    """
    if op < 2:
        m = 2 * free.shape[0]
        fw = np.zeros(m)
        Jw = np.zeros((m, m))
        for i in range(X.shape[0]):
            if op == 0:
                _aug_rhs(0, gamma, X[i], e[i], tree, _design_i(design, i), free, nfull, f[i], fw, Jw)
            else:
                _aug_rhs(2, gamma, X[i], e[i], tree, _design_i(design, i), free, nfull, fw, f[i], J[i])
    else:
        for i in range(Y0.shape[0]):
            st, k, nf_ = _dop853(mode, Y0[i], t0, t_end, t_eval, rtol, atol, lim, use_event, e[i], tree,
                                 _design_i(design, i), free, nfull, tabs, Y[i], EV[i], max_nfev)
            status[i] = st
            nwritten[i] = k
            nfev[i] = nf_


def _call(op, tree, design, free, e, *, gamma=0.0, X=None, f=None, J=None, mode=0, Y0=None, t0=0.0, t_end=0.0,
          t_eval=None, rtol=1.0, atol=1.0, lim=None, use_event=False, Y=None, EV=None, status=None, nwritten=None,
          nfev=None, max_nfev=0):
    """:func:`_kernel` with empty arrays for the arguments ``op`` does not use."""
    m = 2 * free.size
    z2 = np.zeros((0, m))
    zi = np.zeros(0, np.int64)
    _kernel(op, float(gamma), z2 if X is None else X, z2 if f is None else f, np.zeros((0, m, m)) if J is None else J,
            int(mode), z2 if Y0 is None else Y0, float(t0), float(t_end), np.zeros(1) if t_eval is None else t_eval,
            float(rtol), float(atol), np.zeros(free.size) if lim is None else lim, bool(use_event), e, tree.arrays,
            design, free, tree.n, _tables(), np.zeros((0, 1, m)) if Y is None else Y,
            np.zeros((0, 1 + m)) if EV is None else EV, zi if status is None else status,
            zi if nwritten is None else nwritten, zi if nfev is None else nfev, int(max_nfev))


# -- the Python side: the tree and the design as arrays ---------------------------------------

class Tree:
    """A description's tree as the arrays the kernels take, with its coordinates.

    Parameters
    ----------
    eqs : ggopt.core.spacecraft.multibody.NonlinearEquations
    solar : ggopt.core.environment.solar.SolarEquations, optional
        The same equations with radiation: its rods and hub sphere join the arrays.
    """

    def __init__(self, eqs, solar=None):
        cc = eqs._c
        self.equations = eqs
        self.solar = solar
        self.n = cc.n
        B = cc.B
        parent = np.array([-1 if p is None else p for p in cc.parent], np.int64)
        r0 = np.array([own[0] if own else 0 for own in cc.body_rots], np.int64)
        r1 = np.array([own[-1] + 1 if own else 0 for own in cc.body_rots], np.int64)
        for own, a, b in zip(cc.body_rots, r0, r1):  # own rotations are consecutive (built body by body)
            assert list(own) == list(range(a, b))
        lp = max(1, max(len(p) for p in cc.path))
        path = np.zeros((B, lp), np.int64)
        plen = np.zeros(B, np.int64)
        for k, p in enumerate(cc.path):
            assert list(p) == sorted(p)
            path[k, :len(p)] = p
            plen[k] = len(p)
        rods = () if solar is None else tuple(solar.physical.rods)
        rod_body = np.array([r.body for r in rods], np.int64)
        rod_c = np.array([[r.diameter, r.optics.specular, r.optics.diffuse] for r in rods], float).reshape(-1, 3)
        hub = np.zeros(3)
        if solar is not None and solar.physical.hub_radius > 0.0:
            ph = solar.physical
            hub[:] = (np.pi * ph.hub_radius ** 2 * (1.0 + 4.0 * ph.hub_optics.diffuse / 9.0),
                      ph.hub_radius / ph.length, solar._root)
        self.arrays = (_arg(parent, np.int64), _arg(cc.rot_axis), _arg(cc.rot_coord, np.int64),
                       _arg(cc.rot_body, np.int64), _arg(r0, np.int64), _arg(r1, np.int64), _arg(path, np.int64),
                       _arg(plen, np.int64), _arg(rod_body, np.int64), _arg(rod_c), _arg(hub))

    def design(self, params):
        """(m, cen, Ib, hinge, damping, stiffness) stacked over N designs, float64, C-contiguous.

        Parameters
        ----------
        params : mapping of str to ndarray (N,)
        """
        cc = self.equations._c
        sol = self.solar
        p, N, dtype = cc.batch(params if sol is None else sol._split(params))
        m, cen, Ib, hinge = cc.mass_properties(p, N, dtype)
        c, k = cc.joint_values(p, N, dtype)
        R = 0 if sol is None else len(sol.physical.rods)
        rodA, rodB = np.zeros((N, R, 3)), np.zeros((N, R, 3))
        srp = np.zeros((N, 6))
        if sol is not None:
            from ..environment.solar import BODY_SHADOW_KEY, SOLAR_KEYS

            for i, rod in enumerate(sol.physical.rods):
                rodA[:, i], rodB[:, i] = sol._vec(rod.a, p, N), sol._vec(rod.b, p, N)
            for j, key in enumerate(SOLAR_KEYS + (BODY_SHADOW_KEY,)):
                srp[:, j] = np.broadcast_to(np.asarray(params.get(key, 0.0), float), (N,))
        return tuple(_arg(a) for a in (m, cen, Ib, hinge, c, k, rodA, rodB, srp))


def tree_of(eqs):
    """(Tree, free coordinate indices) for multibody equations, possibly restricted; None otherwise.

    Parameters
    ----------
    eqs : NonlinearEquations or RestrictedEquations of them
    """
    from ..spacecraft.multibody import NonlinearEquations

    base, free = eqs, None
    if type(eqs).__name__ == "RestrictedEquations":
        base, free = eqs.base, np.asarray(eqs.idx, np.int64)
    solar = None
    if type(base).__name__ == "SolarEquations":
        solar, base = base, base.base
    if not isinstance(base, NonlinearEquations):
        return None
    owner = base if solar is None else solar
    tree = owner.__dict__.get("_compiled_tree")
    if tree is None:
        tree = Tree(base, solar)
        owner._compiled_tree = tree
    if free is None:
        free = np.arange(base.n, dtype=np.int64)
    return tree, _arg(free, np.int64)


def pack_design(eqs, params):
    """The design arrays of ``params`` for ``eqs``, or None when they are not real (complex params).

    Parameters
    ----------
    eqs : NonlinearEquations or RestrictedEquations of them
    params : mapping of str to ndarray (N,)
    """
    if any(np.iscomplexobj(v) for v in params.values()):
        return None
    t = tree_of(eqs)
    if t is None:
        return None
    return t[0].design(params)


def _prepared(eqs, params, e, design=None):
    """(tree, free, design, N, e as a contiguous (N,) array), or None if these equations have no kernel.

    ``design``, given, is :func:`pack_design`'s result for ``params`` (packed once by a caller that
    integrates the same designs many times)."""
    t = tree_of(eqs)
    if design is None:
        design = pack_design(eqs, params)
    if t is None or design is None:
        return None
    design = tuple(_arg(a) for a in design)  # a caller's rows of a packed design: one kernel type
    tree, free = t
    N = design[0].shape[0]
    return tree, free, design, N, _arg(np.broadcast_to(np.asarray(e, float), (N,)))


def rhs(eqs, params, e):
    """x' = f(gamma, X) for X of shape (N, 2n_free), compiled; None if these equations have no kernel.

    Parameters
    ----------
    eqs : NonlinearEquations or RestrictedEquations of them
    params : mapping of str to ndarray (N,)
    e : ndarray, shape (N,) or float
    """
    prep = _prepared(eqs, params, e)
    if prep is None:
        return None
    tree, free, design, N, ee = prep
    nfull = tree.n

    def f(gamma, X):
        X = np.asarray(X)
        cplx = np.iscomplexobj(X)
        Xc = _arg(X, np.complex128 if cplx else float)
        rows = Xc.shape[0]
        if rows == N:
            des, e_ = design, ee
        else:  # a tiled batch: design i repeated rows // N times
            idx = np.arange(rows) // (rows // N)
            des, e_ = tuple(_arg(a[idx]) for a in design), _arg(ee[idx])
        out = np.empty_like(Xc)
        if cplx:
            _rhs_batch(float(np.real(gamma)), Xc, e_, tree.arrays, des, free, nfull, out)
        else:
            _call(0, tree, des, free, e_, gamma=float(np.real(gamma)), X=Xc, f=out)
        return out

    return f


def jacobian(eqs, params, e):
    """(gamma, X) -> (f, J), f of shape (N, m) and J (N, m, m), compiled complex step; None if no kernel.

    Parameters
    ----------
    eqs : NonlinearEquations or RestrictedEquations of them
    params : mapping of str to ndarray (N,)
    e : ndarray, shape (N,) or float
    """
    prep = _prepared(eqs, params, e)
    if prep is None:
        return None
    tree, free, design, N, ee = prep
    m = 2 * free.size

    def fj(gamma, X):
        Xc = _arg(X)
        f = np.empty((N, m))
        J = np.empty((N, m, m))
        _call(1, tree, design, free, ee, gamma=float(gamma), X=Xc, f=f, J=J)
        return f, J

    return fj


#: No cap on the right-hand sides of one integration (the default of :func:`integrate` and :func:`shoot`).
UNLIMITED = np.iinfo(np.int64).max


def integrate(eqs, params, x0, e, t_eval, *, rtol, atol, lim=None, max_nfev=UNLIMITED, design=None, lanes=False,
              threads=1):
    """DOP853 per design from t_eval[0] to t_eval[-1], sampled at t_eval, stopped at a tumble.

    Parameters
    ----------
    eqs : NonlinearEquations or RestrictedEquations of them
    params : mapping of str to ndarray (N,)
    x0 : ndarray, shape (N, 2n_free)
    e : ndarray, shape (N,)
    t_eval : ndarray, shape (T,)
        Increasing anomalies, rad; the run spans t_eval[0] to t_eval[-1].
    rtol, atol : float
        Per design, as solve_ivp's.
    lim : ndarray, shape (n_free,), optional
        Tumbling limits of the angles, rad; None: no event.
    max_nfev : int
        Right-hand sides per design at most; a design that needs more stops with status -2.
    design : tuple of ndarray, optional
        :func:`pack_design` of ``params``, when the caller has it.
    lanes : bool
        Several designs without radiation: integrate them side by side in
        :mod:`ggopt.core.analysis.lanes` (each with its own steps, as alone; the same numbers to
        rounding, several times faster per design). False: design by design.
    threads : int
        With ``lanes``: the designs in this many groups, integrated at once in as many threads.

    Returns
    -------
    (Y, status, nwritten, event, nfev) or None when these equations have no kernel:
    Y (N, T, 2n) with NaN after a tumble, status (N,) 0 done, 1 tumbled, -1 failed, -2 out of
    ``max_nfev``; event (N, 1 + 2n)
    the tumble's anomaly and state.
    """
    prep = _prepared(eqs, params, e, design)
    if prep is None:
        return None
    tree, free, design, N, ee = prep
    m = 2 * free.size
    t_eval = _arg(t_eval)
    use_event = lim is not None
    limv = _arg(np.broadcast_to(np.asarray(np.inf if lim is None else lim, float), (free.size,)))
    if lanes and N > 1:
        from . import lanes as _lanes

        if _lanes.supported(design):
            return _lanes.integrate_lanes(tree, free, design, _arg(x0), ee, t_eval, rtol=rtol, atol=atol, limv=limv,
                                          use_event=use_event, max_nfev=max_nfev, threads=threads)
    Y = np.full((N, t_eval.size, m), np.nan)
    EV = np.full((N, 1 + m), np.nan)
    status = np.zeros(N, np.int64)
    nw = np.zeros(N, np.int64)
    nfev = np.zeros(N, np.int64)
    _call(2, tree, design, free, ee, mode=0, Y0=_arg(x0), t0=t_eval[0], t_end=t_eval[-1], t_eval=t_eval, rtol=rtol,
          atol=atol, lim=limv, use_event=use_event, Y=Y, EV=EV, status=status, nwritten=nw, nfev=nfev,
          max_nfev=max_nfev)
    return Y, status, nw, EV, nfev


def shoot(eqs, params, x0, e, *, rtol, gamma0=0.0, samples=0, max_nfev=UNLIMITED, design=None):
    """One orbit of the state and its variational equations per design (the monodromy matrix).

    Parameters
    ----------
    eqs : NonlinearEquations or RestrictedEquations of them
    params : mapping of str to ndarray (N,)
    x0 : ndarray, shape (N, 2n_free)
    e : ndarray, shape (N,)
    rtol : float
        Per design; atol = rtol * 1e-3 (as ggopt.core.analysis.floquet.shoot).
    gamma0 : float
        Anomaly at the start, rad.
    samples : int
        Also the states at this many equally spaced anomalies over the orbit.
    max_nfev : int
        Right-hand sides per design at most (status -2 beyond, as :func:`integrate`).
    design : tuple of ndarray, optional
        :func:`pack_design` of ``params``, when the caller has it.

    Returns
    -------
    (x_end (N, m), monodromy (N, m, m), trace integral (N,), samples (N, S, m) or None, status (N,), nfev)
    or None when these equations have no kernel.
    """
    prep = _prepared(eqs, params, e, design)
    if prep is None:
        return None
    tree, free, design, N, ee = prep
    m = 2 * free.size
    size = m + m * m + 1
    Y0 = np.zeros((N, size))
    Y0[:, :m] = x0
    Y0[:, m:m + m * m] = np.eye(m).ravel()
    g1 = gamma0 + 2.0 * np.pi
    t_eval = gamma0 + np.linspace(0.0, 2.0 * np.pi, samples) if samples else np.array([g1])
    t_eval = _arg(t_eval)
    Y = np.full((N, t_eval.size, size), np.nan)
    EV = np.full((N, 1 + size), np.nan)
    status = np.zeros(N, np.int64)
    nw = np.zeros(N, np.int64)
    nfev = np.zeros(N, np.int64)
    limv = np.full(free.size, np.inf)
    _call(2, tree, design, free, ee, mode=1, Y0=Y0, t0=gamma0, t_end=g1, t_eval=t_eval, rtol=rtol, atol=float(rtol) * 1e-3,
          lim=limv, use_event=False, Y=Y, EV=EV, status=status, nwritten=nw, nfev=nfev, max_nfev=max_nfev)
    end = Y[:, -1]
    S = Y[:, :, :m] if samples else None
    return end[:, :m], end[:, m:m + m * m].reshape(N, m, m), end[:, -1], S, status, int(nfev.sum())
