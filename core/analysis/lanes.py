"""The compiled equations and DOP853 over many designs at once, the design axis innermost (SIMD lanes).

:mod:`ggopt.core.analysis.compiled` integrates design after design, each
right-hand side a few thousand scalar operations on one design. Here every
array carries the designs as its last, contiguous axis (``L`` lanes), and
every statement of the equations is a loop over the lanes, which the
compiler turns into vector instructions (4 or 8 designs per instruction);
the work arrays are allocated once per integration, not per right-hand
side. The equations are :func:`ggopt.core.analysis.compiled._kinematics`
and ``_forces`` (docs/model.md section 8), operation for operation except
the sums' grouping in M(q) (the same numbers to rounding; tested against
them and against ``solve_ivp`` on the numpy path).

The integrator is the same DOP853 (:func:`ggopt.core.analysis.compiled._dop853`,
scipy's algorithm, coefficients, error norm and step control), every lane
with its own anomaly, step size, error norm, accepted and rejected steps,
samples and tumble: each design is integrated as if alone. A lane that is done
moves behind the running ones (:func:`_compact`), and the right-hand side's
loops stop at the last running lane, so a batch costs about the sum of its
designs' steps. The hot functions are compiled with numba's ``noalias`` flag
(:func:`_jitable_noalias`): LLVM then vectorizes their loops without run-time
overlap checks, also loops that write several arrays or rows at once.

Only the state equations without radiation (the solar equations and the
variational equations stay on the design-by-design kernels).
"""

from __future__ import annotations

import numpy as np

from .compiled import AVAILABLE, _arg, _tables, jitable, njit

__all__ = ["supported", "integrate_lanes"]


def _jitable_noalias():
    """``jitable`` whose array arguments LLVM may take as not overlapping (numba's ``noalias`` flag).

    Every statement of the equations is a loop over the lanes that reads some arrays and writes others;
    without the flag LLVM checks at run time, before each of the ~1000 loops of a right-hand side, that
    the arrays do not overlap, and gives up vectorizing a loop that writes several. Only for functions
    whose arguments, where one is written, are distinct arrays or non-overlapping rows (checked at each
    call site below; views of one array that are only read are allowed).
    """
    if not AVAILABLE:  # pragma: no cover - numba missing: the plain functions
        return jitable
    from numba.core.compiler import CompilerBase, DefaultPassBuilder, Flags

    if not hasattr(Flags, "noalias"):  # pragma: no cover - a numba without the flag: the same numbers, slower
        return jitable

    class NoAlias(CompilerBase):
        def define_pipelines(self):
            self.state.flags.noalias = True
            return [DefaultPassBuilder.define_nopython_pipeline(self.state)]

    return jitable(pipeline_class=NoAlias)


jitable_na = _jitable_noalias()


#: fdlibm's __kernel_sin and __kernel_cos (|r| <= pi/4) and its two-part pi/2 (Cody and Waite)
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_PIO2_1, _PIO2_1T, _INVPIO2 = 1.57079632673412561417e+00, 6.07710050650619224932e-11, 6.36619772367581382433e-01


@jitable
def _sincos(x, s, c):
    """s, c = sin x, cos x of every lane (:func:`_sincos_n` over all of x)."""
    _sincos_n(x, s, c, x.shape[0])


@jitable_na
def _sincos_n(x, s, c, La):
    """s, c = sin x, cos x of the first La lanes, in loops the compiler vectorizes (libm's sin is a call per lane).

    fdlibm's polynomials after reducing x by the nearest multiple of pi/2 (two-part pi/2): within 2 ulp
    of libm for |x| <= 1e5 rad, 1e-20 absolute next to a zero (tested); beyond 1e5 rad, libm's own.
    """
    big = 0
    for d in range(La):
        xx = x[d]
        n = np.floor(xx * _INVPIO2 + 0.5)
        r = (xx - n * _PIO2_1) - n * _PIO2_1T
        z = r * r
        sp = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
        cp = 1.0 - 0.5 * z + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
        k = n - 4.0 * np.floor(n * 0.25)  # the quadrant, 0..3
        odd = k == 1.0 or k == 3.0
        a = cp if odd else sp
        b = sp if odd else cp
        s[d] = -a if k >= 2.0 else a
        c[d] = -b if (k == 1.0 or k == 2.0) else b
        big += abs(xx) > 1e5
    if big:
        for d in range(La):
            s[d] = np.sin(x[d])
            c[d] = np.cos(x[d])


@jitable_na
def _joint(Rp, op, hk, Rc, ok, La):
    """Rc = Rp (the parent's rotation) and ok = op + Rp hk (the joint's place), one pass (rows of one array
    as separate arguments: no overlap to check)."""
    for d in range(La):
        p00, p01, p02 = Rp[0, 0, d], Rp[0, 1, d], Rp[0, 2, d]
        p10, p11, p12 = Rp[1, 0, d], Rp[1, 1, d], Rp[1, 2, d]
        p20, p21, p22 = Rp[2, 0, d], Rp[2, 1, d], Rp[2, 2, d]
        Rc[0, 0, d], Rc[0, 1, d], Rc[0, 2, d] = p00, p01, p02
        Rc[1, 0, d], Rc[1, 1, d], Rc[1, 2, d] = p10, p11, p12
        Rc[2, 0, d], Rc[2, 1, d], Rc[2, 2, d] = p20, p21, p22
        h0, h1, h2 = hk[0, d], hk[1, d], hk[2, d]
        ok[0, d] = op[0, d] + (p00 * h0 + p01 * h1 + p02 * h2)
        ok[1, d] = op[1, d] + (p10 * h0 + p11 * h1 + p12 * h2)
        ok[2, d] = op[2, d] + (p20 * h0 + p21 * h1 + p22 * h2)


@jitable_na
def _rotate(cur, nxt, ur, sn, cs, a0, a1, a2, La):
    """ur = cur a and nxt = cur Rt, Rt = I + s A + (1 - c) A A (Rodrigues, A = [a]x; (A A)[:, j] = a a_j - delta_j,
    a unit), one pass: compiled._kinematics' operations, in its order."""
    B00, B10, B20 = a0 * a0 - 1.0, a1 * a0 - 0.0, a2 * a0 - 0.0
    B01, B11, B21 = a0 * a1 - 0.0, a1 * a1 - 1.0, a2 * a1 - 0.0
    B02, B12, B22 = a0 * a2 - 0.0, a1 * a2 - 0.0, a2 * a2 - 1.0
    m0, m1, m2 = -a0, -a1, -a2
    for d in range(La):
        sd = sn[d]
        cd = 1.0 - cs[d]
        for i in range(3):
            c0, c1, c2 = cur[i, 0, d], cur[i, 1, d], cur[i, 2, d]
            ur[i, d] = c0 * a0 + c1 * a1 + c2 * a2
            nxt[i, 0, d] = c0 + sd * (c0 * 0.0 + c1 * a2 + c2 * m1) + cd * (c0 * B00 + c1 * B10 + c2 * B20)
            nxt[i, 1, d] = c1 + sd * (c0 * m2 + c1 * 0.0 + c2 * a0) + cd * (c0 * B01 + c1 * B11 + c2 * B21)
            nxt[i, 2, d] = c2 + sd * (c0 * a1 + c1 * m0 + c2 * 0.0) + cd * (c0 * B02 + c1 * B12 + c2 * B22)


@jitable_na
def _inertia(Rk, Ibk, Iwk, La):
    """Iwk = Rk Ibk Rk^T in one pass (T = Rk Ibk in registers), the sums in compiled._kinematics' order."""
    for d in range(La):
        r00, r01, r02 = Rk[0, 0, d], Rk[0, 1, d], Rk[0, 2, d]
        r10, r11, r12 = Rk[1, 0, d], Rk[1, 1, d], Rk[1, 2, d]
        r20, r21, r22 = Rk[2, 0, d], Rk[2, 1, d], Rk[2, 2, d]
        b00, b01, b02 = Ibk[0, 0, d], Ibk[0, 1, d], Ibk[0, 2, d]
        b10, b11, b12 = Ibk[1, 0, d], Ibk[1, 1, d], Ibk[1, 2, d]
        b20, b21, b22 = Ibk[2, 0, d], Ibk[2, 1, d], Ibk[2, 2, d]
        t00 = r00 * b00 + r01 * b10 + r02 * b20
        t01 = r00 * b01 + r01 * b11 + r02 * b21
        t02 = r00 * b02 + r01 * b12 + r02 * b22
        t10 = r10 * b00 + r11 * b10 + r12 * b20
        t11 = r10 * b01 + r11 * b11 + r12 * b21
        t12 = r10 * b02 + r11 * b12 + r12 * b22
        t20 = r20 * b00 + r21 * b10 + r22 * b20
        t21 = r20 * b01 + r21 * b11 + r22 * b21
        t22 = r20 * b02 + r21 * b12 + r22 * b22
        Iwk[0, 0, d] = t00 * r00 + t01 * r01 + t02 * r02
        Iwk[0, 1, d] = t00 * r10 + t01 * r11 + t02 * r12
        Iwk[0, 2, d] = t00 * r20 + t01 * r21 + t02 * r22
        Iwk[1, 0, d] = t10 * r00 + t11 * r01 + t12 * r02
        Iwk[1, 1, d] = t10 * r10 + t11 * r11 + t12 * r12
        Iwk[1, 2, d] = t10 * r20 + t11 * r21 + t12 * r22
        Iwk[2, 0, d] = t20 * r00 + t21 * r01 + t22 * r02
        Iwk[2, 1, d] = t20 * r10 + t21 * r11 + t22 * r12
        Iwk[2, 2, d] = t20 * r20 + t21 * r21 + t22 * r22


@jitable_na
def _kin(q, tree, des, W, La):
    """R, o, u, x, Iw, Jx, Jw, Jr, the mass centre cc and M(q) of the first La lanes, in the work arrays ``W``."""
    parent, axis, rcoord, rbody, r0, r1, path, plen = tree[:8]
    m, cen, Ib, hinge = des[:4]
    R, o, u, x, Iw, Jx, Jw, Jr, cc, M, Rc, T, sn, cs, mt, IJ = W[:16]
    onp = W[31]
    n3 = hinge.shape[1]  # 3, as a run-time value: the compiler keeps these loops rolled
    B = parent.shape[0]
    n = q.shape[0]
    for k in range(B):
        pk = parent[k]
        if pk < 0:
            for i in range(n3):
                for j in range(n3):
                    v = 1.0 if i == j else 0.0
                    for d in range(La):
                        Rc[i, j, d] = v
                for d in range(La):
                    o[k, i, d] = 0.0
        else:
            _joint(R[pk], o[pk], hinge[k], Rc, o[k], La)
        cur, nxt = Rc, T  # two buffers in turn; the last rotation writes R[k]
        for r in range(r0[k], r1[k]):
            if r == r1[k] - 1:
                nxt = R[k]
            _sincos_n(q[rcoord[r]], sn, cs, La)
            _rotate(cur, nxt, u[r], sn, cs, axis[r, 0], axis[r, 1], axis[r, 2], La)
            cur, nxt = nxt, cur
        if r1[k] == r0[k]:
            for i in range(n3):
                for j in range(n3):
                    for d in range(La):
                        R[k, i, j, d] = Rc[i, j, d]
    for d in range(La):
        mt[d] = 0.0
        cc[0, d] = 0.0
        cc[1, d] = 0.0
        cc[2, d] = 0.0
    for k in range(B):
        Rk, ok, ck, xk, mk = R[k], o[k], cen[k], x[k], m[k]
        for d in range(La):
            x0 = ok[0, d] + (Rk[0, 0, d] * ck[0, d] + Rk[0, 1, d] * ck[1, d] + Rk[0, 2, d] * ck[2, d])
            x1 = ok[1, d] + (Rk[1, 0, d] * ck[0, d] + Rk[1, 1, d] * ck[1, d] + Rk[1, 2, d] * ck[2, d])
            x2 = ok[2, d] + (Rk[2, 0, d] * ck[0, d] + Rk[2, 1, d] * ck[1, d] + Rk[2, 2, d] * ck[2, d])
            xk[0, d] = x0
            xk[1, d] = x1
            xk[2, d] = x2
            md = mk[d]
            mt[d] += md
            cc[0, d] += md * x0
            cc[1, d] += md * x1
            cc[2, d] += md * x2
        _inertia(Rk, Ib[k], Iw[k], La)  # Iw = R Ib R^T
    for i in range(n3):
        for d in range(La):
            cc[i, d] /= mt[d]
    # Jx and Jw keep the zeros of _work where a body's path has no coordinate (the same in every call)
    for k in range(B):
        for p in range(plen[k]):
            r = path[k, p]
            j = rcoord[r]
            b = rbody[r]
            for d in range(La):
                u0, u1, u2 = u[r, 0, d], u[r, 1, d], u[r, 2, d]
                e0, e1, e2 = x[k, 0, d] - o[b, 0, d], x[k, 1, d] - o[b, 1, d], x[k, 2, d] - o[b, 2, d]
                Jw[k, 0, j, d] = u0
                Jw[k, 1, j, d] = u1
                Jw[k, 2, j, d] = u2
                Jx[k, 0, j, d] = u1 * e2 - u2 * e1
                Jx[k, 1, j, d] = u2 * e0 - u0 * e2
                Jx[k, 2, j, d] = u0 * e1 - u1 * e0
    # Jr = Jx - (sum_k m_k Jx_k) / mt, the three components in one pass (sv: the sums)
    sv = W[28]
    for j in range(n):
        first = True
        for k in range(B):
            if onp[k, j]:  # else Jx[k, :, j] is zero
                mk = m[k]
                for d in range(La):
                    md = mk[d]
                    sv[0, d] = (0.0 if first else sv[0, d]) + md * Jx[k, 0, j, d]
                    sv[1, d] = (0.0 if first else sv[1, d]) + md * Jx[k, 1, j, d]
                    sv[2, d] = (0.0 if first else sv[2, d]) + md * Jx[k, 2, j, d]
                first = False
        if first:
            for i in range(n3):
                for d in range(La):
                    sv[i, d] = 0.0
        for k in range(B):
            for d in range(La):
                mtd = mt[d]
                Jr[k, 0, j, d] = Jx[k, 0, j, d] - sv[0, d] / mtd
                Jr[k, 1, j, d] = Jx[k, 1, j, d] - sv[1, d] / mtd
                Jr[k, 2, j, d] = Jx[k, 2, j, d] - sv[2, d] / mtd
    # the mass matrix: M = sum_k m_k Jr_k^T Jr_k + Jw_k^T (Iw_k Jw_k)
    for k in range(B):
        for mm in range(n):
            if not onp[k, mm]:  # Jw[k, :, mm] and IJ[k, :, mm] stay zero
                continue
            for d in range(La):
                j0, j1, j2 = Jw[k, 0, mm, d], Jw[k, 1, mm, d], Jw[k, 2, mm, d]
                IJ[k, 0, mm, d] = Iw[k, 0, 0, d] * j0 + Iw[k, 0, 1, d] * j1 + Iw[k, 0, 2, d] * j2
                IJ[k, 1, mm, d] = Iw[k, 1, 0, d] * j0 + Iw[k, 1, 1, d] * j1 + Iw[k, 1, 2, d] * j2
                IJ[k, 2, mm, d] = Iw[k, 2, 0, d] * j0 + Iw[k, 2, 1, d] * j1 + Iw[k, 2, 2, d] * j2
    for l in range(n):  # one pass per body: the three components' terms in the order of the sum
        for mm in range(l, n):
            Mr = M[l, mm]
            for k in range(B):
                mk = m[k]
                r0, r1, r2, s0, s1, s2 = Jr[k, 0, l], Jr[k, 1, l], Jr[k, 2, l], Jr[k, 0, mm], Jr[k, 1, mm], Jr[k, 2, mm]
                w0, w1, w2, v0, v1, v2 = Jw[k, 0, l], Jw[k, 1, l], Jw[k, 2, l], IJ[k, 0, mm], IJ[k, 1, mm], IJ[k, 2, mm]
                for d in range(La):
                    acc = 0.0 if k == 0 else Mr[d]
                    acc += mk[d] * r0[d] * s0[d] + w0[d] * v0[d]
                    acc += mk[d] * r1[d] * s1[d] + w1[d] * v1[d]
                    acc += mk[d] * r2[d] * s2[d] + w2[d] * v2[d]
                    Mr[d] = acc
    for l in range(n):
        for mm in range(l):
            for d in range(La):
                M[l, mm, d] = M[mm, l, d]




@jitable_na
def _frc(gamma, q, qd, e, tree, des, W, La):
    """The forces of M q'' = forces (in gamma) of the first La lanes into W's F, from :func:`_kin`'s arrays."""
    parent, axis, rcoord, rbody, r0, r1, path, plen = tree[:8]
    m, cen, Ib, hinge, cdm, ksm = des[:6]
    R, o, u, x, Iw, Jx, Jw, Jr, cc, M, Rc, T, sn, cs, mt, IJ = W[:16]
    w, v, qdt, qdr, uq, du, vo, F, sc = W[16:25]
    bw, bx, ln, onp = W[28], W[29], W[30], W[31]
    n3 = hinge.shape[1]  # 3, as a run-time value: the compiler keeps these loops rolled
    B = parent.shape[0]
    nr = axis.shape[0]
    n = q.shape[0]
    nu, nup, n2, inv, rat = sc[0], sc[1], sc[2], sc[3], sc[4]
    _sincos_n(gamma, inv, rat, La)
    for d in range(La):
        ec = 1.0 + e[d] * rat[d]
        nu[d] = ec * ec
        nup[d] = -2.0 * e[d] * inv[d] * ec
        n2[d] = ec * ec * ec
    for j in range(n):
        for d in range(La):
            qdt[j, d] = nu[d] * qd[j, d]
    for k in range(B):
        for i in range(n3):
            for d in range(La):
                w[k, i, d] = 0.0
                v[k, i, d] = 0.0
            for j in range(n):
                if not onp[k, j]:  # Jw[k, :, j] and Jx[k, :, j] are zero
                    continue
                for d in range(La):
                    w[k, i, d] += Jw[k, i, j, d] * qdt[j, d]
                    v[k, i, d] += Jx[k, i, j, d] * qdt[j, d]
    for r in range(nr):
        for d in range(La):
            qdr[r, d] = qdt[rcoord[r], d]
        for i in range(n3):
            for d in range(La):
                uq[r, i, d] = u[r, i, d] * qdr[r, d]
    for r in range(nr):
        b = rbody[r]
        for i in range(n3):
            for d in range(La):
                bw[i, d] = 0.0
        for p in range(plen[b]):
            s_ = path[b, p]
            if s_ < r:
                for i in range(n3):
                    for d in range(La):
                        bw[i, d] += uq[s_, i, d]
        for d in range(La):
            p0, p1, p2 = bw[0, d], bw[1, d], bw[2, d]
            du[r, 0, d] = p1 * u[r, 2, d] - p2 * u[r, 1, d]
            du[r, 1, d] = p2 * u[r, 0, d] - p0 * u[r, 2, d]
            du[r, 2, d] = p0 * u[r, 1, d] - p1 * u[r, 0, d]
    for i in range(n3):
        for d in range(La):
            vo[0, i, d] = 0.0
    for b in range(1, B):
        pb = parent[b]
        for i in range(n3):
            for d in range(La):
                vo[b, i, d] = 0.0
        for p in range(plen[pb]):
            r = path[pb, p]
            rb = rbody[r]
            for d in range(La):
                e0, e1, e2 = o[b, 0, d] - o[rb, 0, d], o[b, 1, d] - o[rb, 1, d], o[b, 2, d] - o[rb, 2, d]
                vo[b, 0, d] += uq[r, 1, d] * e2 - uq[r, 2, d] * e1
                vo[b, 1, d] += uq[r, 2, d] * e0 - uq[r, 0, d] * e2
                vo[b, 2, d] += uq[r, 0, d] * e1 - uq[r, 1, d] * e0
    for l in range(n):
        for d in range(La):
            F[l, d] = 0.0
    for b in range(B):
        for i in range(n3):
            for d in range(La):
                bw[i, d] = 0.0
                bx[i, d] = 0.0
        for p in range(plen[b]):
            r = path[b, p]
            rb = rbody[r]
            for d in range(La):
                qr = qdr[r, d]
                du0, du1, du2 = du[r, 0, d], du[r, 1, d], du[r, 2, d]
                u0, u1, u2 = u[r, 0, d], u[r, 1, d], u[r, 2, d]
                bw[0, d] += du0 * qr
                bw[1, d] += du1 * qr
                bw[2, d] += du2 * qr
                e0, e1, e2 = x[b, 0, d] - o[rb, 0, d], x[b, 1, d] - o[rb, 1, d], x[b, 2, d] - o[rb, 2, d]
                f0, f1, f2 = v[b, 0, d] - vo[rb, 0, d], v[b, 1, d] - vo[rb, 1, d], v[b, 2, d] - vo[rb, 2, d]
                bx[0, d] += ((du1 * e2 - du2 * e1) + (u1 * f2 - u2 * f1)) * qr
                bx[1, d] += ((du2 * e0 - du0 * e2) + (u2 * f0 - u0 * f2)) * qr
                bx[2, d] += ((du0 * e1 - du1 * e0) + (u0 * f1 - u1 * f0)) * qr
        for d in range(La):
            bw0, bw1, bw2 = bw[0, d], bw[1, d], bw[2, d]
            bx0, bx1, bx2 = bx[0, d], bx[1, d], bx[2, d]
            Om = -nu[d]
            Omd = -(nu[d] * nup[d])
            nn = n2[d]
            rr0 = x[b, 0, d] - cc[0, d]
            rr1 = x[b, 1, d] - cc[1, d]
            rr2 = x[b, 2, d] - cc[2, d]
            g0 = nn * (-rr0)
            g1 = nn * (-rr1)
            g2 = nn * (3.0 * rr2 - rr2)
            ov0, ov2 = Om * v[b, 2, d], -Om * v[b, 0, d]
            oor0, oor2 = Om * rr2, -Om * rr0
            oo0, oo2 = Om * oor2, -Om * oor0
            odr0, odr2 = Omd * rr2, -Omd * rr0
            mb = m[b, d]
            l0 = mb * (bx0 + 2.0 * ov0 + oo0 + odr0 - g0)
            l1 = mb * (bx1 - g1)
            l2 = mb * (bx2 + 2.0 * ov2 + oo2 + odr2 - g2)
            wa0, wa1, wa2 = w[b, 0, d], Om + w[b, 1, d], w[b, 2, d]
            ow0, ow2 = Om * w[b, 2, d], -Om * w[b, 0, d]
            a0 = bw0 + ow0
            a1 = bw1 + Omd
            a2 = bw2 + ow2
            I00, I01, I02 = Iw[b, 0, 0, d], Iw[b, 0, 1, d], Iw[b, 0, 2, d]
            I10, I11, I12 = Iw[b, 1, 0, d], Iw[b, 1, 1, d], Iw[b, 1, 2, d]
            I20, I21, I22 = Iw[b, 2, 0, d], Iw[b, 2, 1, d], Iw[b, 2, 2, d]
            Ia0 = I00 * wa0 + I01 * wa1 + I02 * wa2
            Ia1 = I10 * wa0 + I11 * wa1 + I12 * wa2
            Ia2 = I20 * wa0 + I21 * wa1 + I22 * wa2
            c0 = wa1 * Ia2 - wa2 * Ia1
            c1 = wa2 * Ia0 - wa0 * Ia2
            c2 = wa0 * Ia1 - wa1 * Ia0
            n0 = (I00 * a0 + I01 * a1 + I02 * a2) + c0 - 3.0 * nn * (-I12)
            n1 = (I10 * a0 + I11 * a1 + I12 * a2) + c1 - 3.0 * nn * I02
            nz = (I20 * a0 + I21 * a1 + I22 * a2) + c2
            # the six body sums go to the work row of this lane, then into F below
            ln[0, d] = l0
            ln[1, d] = l1
            ln[2, d] = l2
            ln[3, d] = n0
            ln[4, d] = n1
            ln[5, d] = nz
        for l in range(n):
            for d in range(La):
                F[l, d] -= (Jr[b, 0, l, d] * ln[0, d] + Jr[b, 1, l, d] * ln[1, d] + Jr[b, 2, l, d] * ln[2, d]
                            + Jw[b, 0, l, d] * ln[3, d] + Jw[b, 1, l, d] * ln[4, d] + Jw[b, 2, l, d] * ln[5, d])
    for d in range(La):
        inv[d] = 1.0 / (nu[d] * nu[d])
        rat[d] = nup[d] / nu[d]
    for l in range(n):
        for d in range(La):
            F[l, d] = F[l, d] - cdm[l, d] * qdt[l, d] - ksm[l, d] * q[l, d]
    for l in range(n):
        for d in range(La):
            sn[d] = 0.0
        for j in range(n):
            for d in range(La):
                sn[d] += M[l, j, d] * qd[j, d]
        for d in range(La):
            F[l, d] = F[l, d] * inv[d] - rat[d] * sn[d]




@jitable_na
def _rhs(gamma, X, e, tree, des, free, W, out, La):
    """x' of the free coordinates of the first La lanes: X (2 nf, L) -> out (2 nf, L)."""
    M, F = W[9], W[23]
    q, qd, A = W[25], W[26], W[27]
    nf = free.shape[0]
    # the coordinates that are not free stay at the zeros of _work
    for i in range(nf):
        for d in range(La):
            q[free[i], d] = X[i, d]
            qd[free[i], d] = X[nf + i, d]
    _kin(q, tree, des, W, La)
    _frc(gamma, q, qd, e, tree, des, W, La)
    # M_ff y = F_f by Gaussian elimination without pivoting (M is SPD), lane by lane in step; in M itself
    # when every coordinate is free (M is computed afresh in each call)
    whole = nf == M.shape[0]
    for i in range(nf):
        whole = whole and free[i] == i
    if whole:
        A = M
    for i in range(nf):
        if not whole:
            for j in range(nf):
                for d in range(La):
                    A[i, j, d] = M[free[i], free[j], d]
        for d in range(La):
            out[nf + i, d] = F[free[i], d]
        for d in range(La):
            out[i, d] = X[nf + i, d]
    y = out[nf:]
    fac = W[12]
    for kk in range(nf):
        for i in range(kk + 1, nf):
            for d in range(La):
                fac[d] = A[i, kk, d] / A[kk, kk, d]
            for j in range(kk + 1, nf):
                for d in range(La):
                    A[i, j, d] -= fac[d] * A[kk, j, d]
            for d in range(La):
                y[i, d] -= fac[d] * y[kk, d]
    for i in range(nf - 1, -1, -1):
        for j in range(i + 1, nf):
            for d in range(La):
                y[i, d] -= A[i, j, d] * y[j, d]
        for d in range(La):
            y[i, d] = y[i, d] / A[i, i, d]



def _work(tree, free, L):
    """The work arrays of :func:`_kin`, :func:`_frc` and :func:`_rhs` for L lanes (zeros; W[31] the coordinates on each body's path)."""
    parent, axis = tree[0], tree[1]
    B, nr = parent.shape[0], axis.shape[0]
    n = int(np.max(tree[2])) + 1 if nr else 0
    nf = free.shape[0]
    onp = np.zeros((B, n))  # 1 where body k's path has coordinate j (Jx[k, :, j], Jw[k, :, j] not zero)
    for k in range(B):
        for r in tree[6][k, :tree[7][k]]:
            onp[k, tree[2][r]] = 1.0
    z = np.zeros
    return (z((B, 3, 3, L)), z((B, 3, L)), z((nr, 3, L)), z((B, 3, L)), z((B, 3, 3, L)), z((B, 3, n, L)),
            z((B, 3, n, L)), z((B, 3, n, L)), z((3, L)), z((n, n, L)), z((3, 3, L)), z((3, 3, L)), z(L), z(L), z(L),
            z((B, 3, n, L)),
            z((B, 3, L)), z((B, 3, L)), z((n, L)), z((nr, L)), z((nr, 3, L)), z((nr, 3, L)), z((B, 3, L)), z((n, L)),
            z((5, L)), z((n, L)), z((n, L)), z((nf, nf, L)), z((3, L)), z((3, L)), z((6, L)), onp)


@jitable_na
def _stage(K, A, s, ns, y, h, out, La):
    """out = y + h sum_{j < ns} K[j] A[s, j] (the sums in compiled._dop853's order), the sums over all lanes
    in one pass per term (K's stages are contiguous), the update in the first La."""
    size, L = y.shape
    Kf = K.reshape((K.shape[0], size * L))
    of = out.reshape(size * L)
    for j in range(ns):
        a = A[s, j]
        Kj = Kf[j]
        for x in range(size * L):
            of[x] = (0.0 if j == 0 else of[x]) + Kj[x] * a
    for i in range(size):
        for d in range(La):
            out[i, d] = y[i, d] + out[i, d] * h[d]


@jitable
def _dense_lane(Fd, y, d, t_old, h, t, out):
    """The dense output of lane d at t (compiled._dense, the same operations)."""
    xx = (t - t_old) / h
    P = Fd.shape[0]
    for i in range(out.shape[0]):
        acc = 0.0
        for ii in range(P):
            acc += Fd[P - 1 - ii, i, d]
            if ii % 2 == 0:
                acc *= xx
            else:
                acc *= 1.0 - xx
        out[i] = acc + y[i, d]


@jitable
def _event_lane(y, d, lim, nf):
    g = np.inf
    for i in range(nf):
        dd = lim[i] - abs(y[i, d])
        if dd < g:
            g = dd
    return g


@jitable_na
def _errors(K, E5, E3, ns, y, ynew, rtol, atol, a5, a3, e5, e3, La):
    """e5, e3 of the first La lanes: the two error sums of compiled._dop853's norm (the same operations).

    a5, a3 (size, L): the error estimates, each term in one pass over all lanes.
    """
    size, L = y.shape
    Kf = K.reshape((K.shape[0], size * L))
    a5f = a5.reshape(size * L)
    a3f = a3.reshape(size * L)
    for j in range(ns + 1):
        c5 = E5[j]
        c3 = E3[j]
        Kj = Kf[j]
        for x in range(size * L):
            a5f[x] = (0.0 if j == 0 else a5f[x]) + Kj[x] * c5
            a3f[x] = (0.0 if j == 0 else a3f[x]) + Kj[x] * c3
    for i in range(size):
        for d in range(La):
            sc = atol + max(abs(y[i, d]), abs(ynew[i, d])) * rtol
            e5[d] = (0.0 if i == 0 else e5[d]) + (a5[i, d] / sc) ** 2
            e3[d] = (0.0 if i == 0 else e3[d]) + (a3[i, d] / sc) ** 2


@jitable_na
def _interpolant(K, D, y, ynew, h, ns, Fd, La):
    """Fd: the dense output's coefficients of the first La lanes (compiled._dop853's, the same operations)."""
    size, L = y.shape
    nse = K.shape[0]
    P = Fd.shape[0]
    for i in range(size):
        for d in range(La):
            hd = h[d]
            dy = ynew[i, d] - y[i, d]
            Fd[0, i, d] = dy
            Fd[1, i, d] = hd * K[0, i, d] - dy
            Fd[2, i, d] = 2 * dy - hd * (K[ns, i, d] + K[0, i, d])
    Kf = K.reshape((nse, size * L))
    Ff = Fd.reshape((P, size * L))
    for r in range(P - 3):
        Fr = Ff[3 + r]
        for j in range(nse):
            c = D[r, j]
            Kj = Kf[j]
            for x in range(size * L):
                Fr[x] = (0.0 if j == 0 else Fr[x]) + c * Kj[x]
        for i in range(size):
            for d in range(La):
                Fd[3 + r, i, d] = h[d] * Fd[3 + r, i, d]


@jitable
def _start(y, K, t0, t_end, rtol, atol, h, h_abs, w, k):
    """select_initial_step (scipy.integrate._ivp.common) of every lane: k = 0 before f(t0 + h0), 1 after.

    k = 0: h = h0 and w = y + h0 f0 (where f is to be evaluated); k = 1 (w = f(t0 + h0, y + h0 f0)): h_abs.
    """
    size, L = y.shape
    interval = abs(t_end - t0)
    for d in range(L):
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for i in range(size):
            sc = atol + abs(y[i, d]) * rtol
            s0 += (y[i, d] / sc) ** 2
            s1 += (K[0, i, d] / sc) ** 2
            if k == 1:
                s2 += ((w[i, d] - K[0, i, d]) / sc) ** 2
        d0 = np.sqrt(s0 / size)
        d1 = np.sqrt(s1 / size)
        h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        h0 = min(h0, interval)
        if k == 0:
            h[d] = h0
            for i in range(size):
                w[i, d] = y[i, d] + h0 * K[0, i, d]
        else:
            d2 = np.sqrt(s2 / size) / h0
            if d1 <= 1e-15 and d2 <= 1e-15:
                h1 = max(1e-6, h0 * 1e-3)
            else:
                h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
            h_abs[d] = min(100 * h0, h1, interval)


@jitable
def _swap(a, i, j):
    """Exchange columns (lanes) i and j of a 2-d array."""
    for r in range(a.shape[0]):
        v = a[r, i]
        a[r, i] = a[r, j]
        a[r, j] = v


@jitable
def _compact(La, run, y, fcur, lanef, lanei, laneb, packed):
    """Move the running lanes to the front (every lane's state and design with it): the new La.

    A lane's arithmetic does not depend on its place, so the numbers are the same; the loops of the
    right-hand side then stop at the last running lane. lanef, lanei, laneb: the per-lane floats,
    integers and flags of _dop853_lanes; packed: the designs and e (integrate_lanes).
    """
    j = 0
    for d in range(La):
        if not run[d]:
            continue
        if d != j:
            _swap(y, d, j)
            _swap(fcur, d, j)
            _swap(lanef, d, j)
            _swap(packed, d, j)
            _swap(lanei, d, j)
            _swap(laneb, d, j)
        j += 1
    return j


@njit(cache=True, error_model="numpy", nogil=True)
def _dop853_lanes(y0, t0, t_end, t_eval, rtol, atol, lim, use_event, e, tree, des, packed, free, tabs, W,
                  Y, EV, status, nwritten, nfev, max_nfev):
    """:func:`ggopt.core.analysis.compiled._dop853` (mode 0) for every lane, each with its own steps.

    y0 (size, L); Y (L, T, size), EV (L, 1 + size); status, nwritten, nfev (L,) as compiled._dop853's.
    One call of the right-hand side (stage s of every lane at once) in the loop below. Lanes that are
    done move behind the running ones (perm: the design of each place), so the work shrinks with them;
    e and des are views of ``packed`` (integrate_lanes), permuted in place.
    """
    A, Bc, C, E3, E5, D, ns, nse, P = tabs
    nf = free.shape[0]
    size = y0.shape[0]
    L = y0.shape[1]
    T = t_eval.shape[0]
    K = np.zeros((nse, size, L))
    B2 = Bc.reshape((1, Bc.shape[0]))
    y = y0.copy()
    ynew = np.zeros((size, L))
    tmp = np.zeros((size, L))
    Fd = np.zeros((P, size, L))
    fcur = np.zeros((size, L))
    a5 = np.zeros((size, L))
    a3 = np.zeros((size, L))
    lanef = np.zeros((3, L))  # by place: anomaly, step size, event function
    t, h_abs, g_old = lanef[0], lanef[1], lanef[2]
    tl = np.zeros(L)
    h = np.zeros(L)
    t_new = np.zeros(L)
    lane = np.zeros((3, L))
    e5, e3, gnew = lane[0], lane[1], lane[2]
    laneb = np.zeros((3, L), np.bool_)
    run, fresh, rejected = laneb[0], laneb[1], laneb[2]  # still integrating; at the start of a step
    acc_ = np.zeros(L, np.bool_)
    need = np.zeros(L, np.bool_)
    hit = np.zeros(L, np.bool_)
    lanei = np.zeros((4, L), np.int64)  # by place: samples written, nfev, status, the design
    ke, nfl, stl, perm = lanei[0], lanei[1], lanei[2], lanei[3]
    row = np.zeros(size)
    La = L
    for d in range(L):
        tl[d] = t0
        t[d] = t0
        g_old[d] = 1.0
        run[d] = True
        fresh[d] = True
        perm[d] = d
    # s = -2: f(t0, y0); s = -1: f(t0 + h0, y0 + h0 f0) (the first step's size); s >= 1: the stages of a step
    s = -2
    first = True
    any_need = False
    while True:
        if s == -2:
            yin, kout = y, K[0]
        elif s == -1:
            _start(y, K, t0, t_end, rtol, atol, h, h_abs, tmp, 0)
            for d in range(L):
                tl[d] = t0 + h[d]
            yin, kout = tmp, ynew
        elif s == 0:
            if first:
                first = False
                _start(y, K, t0, t_end, rtol, atol, h, h_abs, ynew, 1)
                for d in range(L):
                    nfl[d] = 2
                    g_old[d] = _event_lane(y, d, lim, nf) if use_event else 1.0
                    for i in range(size):
                        fcur[i, d] = K[0, i, d]
                    if not t0 < t_end:
                        run[d] = False
            La = _compact(La, run, y, fcur, lanef, lanei, laneb, packed)
            # one attempt of a step in every running lane
            nrun = 0
            for d in range(La):
                if not run[d]:
                    continue
                if fresh[d]:
                    if nfl[d] >= max_nfev:
                        stl[d] = -2
                        run[d] = False
                        continue
                    min_step = 10 * abs(np.nextafter(t[d], np.inf) - t[d])
                    if h_abs[d] < min_step:
                        h_abs[d] = min_step
                    rejected[d] = False
                    fresh[d] = False
                min_step = 10 * abs(np.nextafter(t[d], np.inf) - t[d])
                if h_abs[d] < min_step:
                    stl[d] = -1
                    run[d] = False
                    continue
                tn = t[d] + h_abs[d]
                if tn - t_end > 0:
                    tn = t_end
                t_new[d] = tn
                h[d] = tn - t[d]
                h_abs[d] = abs(h[d])
                nrun += 1
            if nrun == 0:
                break
            for i in range(size):
                for d in range(La):
                    K[0, i, d] = fcur[i, d]
            s = 1
            continue
        else:
            if s == ns + 1:
                # the step's error, acceptance and the lanes that need the dense output
                _errors(K, E5, E3, ns, y, ynew, rtol, atol, a5, a3, e5, e3, La)
                any_need = False
                for d in range(La):
                    acc_[d] = False
                    need[d] = False
                    hit[d] = False
                    if not run[d]:
                        continue
                    nfl[d] += ns
                    if e5[d] == 0 and e3[d] == 0:
                        er = 0.0
                    else:
                        er = abs(h[d]) * e5[d] / np.sqrt((e5[d] + 0.01 * e3[d]) * size)
                    if er < 1:
                        factor = 10.0 if er == 0 else min(10.0, 0.9 * er ** (-1.0 / 8.0))
                        if rejected[d]:
                            factor = min(1.0, factor)
                        h_abs[d] *= factor
                        acc_[d] = True
                        need[d] = ke[d] < T and t_eval[ke[d]] <= t_new[d]
                        if use_event:
                            gnew[d] = _event_lane(ynew, d, lim, nf)
                            hit[d] = g_old[d] >= 0 and gnew[d] <= 0
                        any_need = any_need or need[d] or hit[d]
                    else:
                        h_abs[d] *= max(0.2, 0.9 * er ** (-1.0 / 8.0))
                        rejected[d] = True
            if s > ns and not (s < nse and any_need):
                if any_need:
                    _interpolant(K, D, y, ynew, h, ns, Fd, La)
                _accept(t, t_new, t_end, y, ynew, K, ns, nse, Fd, fcur, run, acc_, need, hit, fresh, ke, g_old,
                        gnew, use_event, t_eval, lim, nf, row, Y, EV, stl, nfl, perm, La)
                s = 0
                continue
            # stage s (s < ns: the Runge-Kutta stages; ns: the new state; beyond: the dense output's), one call site
            last = s == ns
            _stage(K, B2 if last else A, 0 if last else s, s, y, h, ynew if last else tmp, La)
            if last:
                for d in range(La):
                    tl[d] = t_new[d]
            else:
                for d in range(La):
                    tl[d] = t[d] + C[s] * h[d]
            yin, kout = (ynew if last else tmp), K[s]
        _rhs(tl, yin, e, tree, des, free, W, kout, La)
        s += 1
    for d in range(L):
        status[perm[d]] = stl[d]
        nfev[perm[d]] = nfl[d]
        nwritten[perm[d]] = ke[d]


@jitable
def _accept(t, t_new, t_end, y, ynew, K, ns, nse, Fd, fcur, run, acc_, need, hit, fresh, ke, g_old, gnew,
            use_event, t_eval, lim, nf, row, Y, EV, status, nfev, perm, La):
    """After an attempt: the accepted lanes' samples, tumble and new state (compiled._dop853's, per lane).

    status, nfev, ke by place; Y and EV by design (perm: the design of each place).
    """
    size = y.shape[0]
    T = t_eval.shape[0]
    for d in range(La):
        if not (run[d] and acc_[d]):
            continue
        if need[d] or hit[d]:
            nfev[d] += nse - ns - 1
        t_old = t[d]
        hd = t_new[d] - t_old
        t_stop = t_new[d]
        pd = perm[d]
        if hit[d]:
            a_, b_ = t_old, t_new[d]
            for _ in range(200):
                mid = 0.5 * (a_ + b_)
                if mid <= a_ or mid >= b_:
                    break
                _dense_lane(Fd, y, d, t_old, hd, mid, row)
                g = np.inf
                for i in range(nf):
                    g = min(g, lim[i] - abs(row[i]))
                if g > 0:
                    a_ = mid
                else:
                    b_ = mid
            t_stop = b_
            _dense_lane(Fd, y, d, t_old, hd, t_stop, row)
            EV[pd, 0] = t_stop
            for i in range(size):
                EV[pd, 1 + i] = row[i]
        while ke[d] < T and t_eval[ke[d]] <= t_stop:
            _dense_lane(Fd, y, d, t_old, hd, t_eval[ke[d]], Y[pd, ke[d]])
            ke[d] += 1
        if hit[d]:
            status[d] = 1
            run[d] = False
            continue
        for i in range(size):
            y[i, d] = ynew[i, d]
            fcur[i, d] = K[ns, i, d]
        t[d] = t_new[d]
        g_old[d] = gnew[d] if use_event else 1.0
        fresh[d] = True
        if not t[d] < t_end:
            run[d] = False


def lanes_design(design, e=None):
    """The design arrays of :func:`ggopt.core.analysis.compiled.pack_design`, the designs last (lanes).

    Parameters
    ----------
    design : tuple of ndarray
        (m, cen, Ib, hinge, damping, stiffness, ...) stacked over N designs (axis 0).
    e : ndarray, shape (N,), optional
        Eccentricities, packed with them.

    Returns
    -------
    (arrays, e, packed): copies, views of one (rows, N) array ``packed`` (its last row e), so that the
    lanes kernel moves a design from lane to lane by exchanging two columns.
    """
    parts = [np.asarray(a, float) for a in design[:6]]
    N = parts[0].shape[0]
    sizes = [a[0].size for a in parts]
    packed = np.zeros((sum(sizes) + 1, N))
    out, r = [], 0
    for a, k in zip(parts, sizes):
        block = packed[r:r + k]
        block[:] = a.reshape(N, k).T
        out.append(block.reshape(a.shape[1:] + (N,)))
        r += k
    if e is not None:
        packed[r] = e
    return tuple(out), packed[r], packed


def supported(design) -> bool:
    """True when the lanes kernel applies: no radiation in any design (the srp strengths zero).

    Parameters
    ----------
    design : tuple of ndarray
        :func:`ggopt.core.analysis.compiled.pack_design`'s arrays.
    """
    return not np.any(design[8][:, 0] != 0.0)


def integrate_lanes(tree, free, design, x0, e, t_eval, *, rtol, atol, limv, use_event, max_nfev, threads=1):
    """The lanes DOP853 over N designs: (Y (N, T, m), status, nwritten, event (N, 1 + m), nfev), as compiled.integrate.

    Parameters
    ----------
    tree : compiled.Tree
    free : ndarray of int
    design : tuple of ndarray
        :func:`ggopt.core.analysis.compiled.pack_design`'s arrays (N designs).
    x0 : ndarray, shape (N, m)
    e : ndarray, shape (N,)
    t_eval : ndarray, shape (T,)
    rtol, atol : float
    limv : ndarray, shape (n_free,)
    use_event : bool
    max_nfev : int
    threads : int
        The designs in this many near-equal groups (at least 2 designs each), each integrated by the
        kernel in its own thread (it releases the GIL): the same numbers, as each design is integrated
        as if alone.
    """
    N = x0.shape[0]
    m = x0.shape[1]
    Y = np.full((N, t_eval.size, m), np.nan)
    EV = np.full((N, 1 + m), np.nan)
    status = np.zeros(N, np.int64)
    nw = np.zeros(N, np.int64)
    nfev = np.zeros(N, np.int64)
    tabs = _tables()

    def run(part):
        a, b = part
        des, ee, packed = lanes_design(tuple(x[a:b] for x in design[:6]), e[a:b])
        _dop853_lanes(_arg(np.ascontiguousarray(x0[a:b].T)), float(t_eval[0]), float(t_eval[-1]), t_eval,
                      float(rtol), float(atol), limv, use_event, ee, tree.arrays[:8], des, packed, free, tabs,
                      _work(tree.arrays, free, b - a), Y[a:b], EV[a:b], status[a:b], nw[a:b], nfev[a:b],
                      int(max_nfev))

    cuts = np.linspace(0, N, max(1, min(int(threads), N // 2)) + 1).round().astype(int)
    parts = list(zip(cuts[:-1], cuts[1:]))
    if len(parts) == 1:
        run(parts[0])
    else:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(len(parts)) as pool:
            list(pool.map(run, parts))
    return Y, status, nw, EV, nfev
