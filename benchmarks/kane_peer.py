"""A peer of ggopt's nonlinear equations: sympy.physics.mechanics (Kane's method), lambdified.

An independent derivation of the equations of docs/model.md section 8 for
any spacecraft description: the tree as sympy reference frames (each joint a
chain of 'Axis' rotations, the hub's 3-2-1 yaw-pitch-roll), the orbiting
frame O rotating at -w(t) about its y axis relative to the inertial frame N,
every body's mass centre located from the spacecraft's mass centre (fixed in
free fall), the gravity-gradient force m n2 (3 (r.z) z - r) and torque
3 n2 z x (I z) on every body, and the joint dampers and springs as torque pairs
between the frames a rotation joins. sympy's KanesMethod forms M(q) u' = f;
lambdify (with common subexpressions) makes numeric functions of them.

Only the mass properties of each body (mass, mass centre, central inertia,
hinge point, evaluated from the description by ggopt) and the joint constants
are shared with ggopt; the kinematics, velocities, accelerations and
generalized forces are sympy's.

Time tau = omega_0 t: w = (1 + e cos gamma)^2 = d gamma / d tau, w' = dw/dtau,
n2 = (1 + e cos gamma)^3. The state integrated is (q, dq/dgamma), as ggopt's.
"""

from __future__ import annotations

import time

import numpy as np


def derive(eqs, params):
    """Kane's equations of ``eqs.spacecraft`` for one design, as numeric functions.

    Parameters
    ----------
    eqs : ggopt.core.spacecraft.multibody.NonlinearEquations
    params : mapping of str to ndarray (1,)

    Returns
    -------
    (rhs, seconds): rhs(gamma, x, e) -> dx/dgamma for x = (q, dq/dgamma), and the derivation time.
    """
    import sympy as sp
    import sympy.physics.mechanics as me

    t0 = time.perf_counter()
    cc = eqs._c
    p, N1, dtype = cc.batch(params)
    m, cen, Ib, hinge = (a[0] for a in cc.mass_properties(p, N1, dtype))
    damp, stiff = (a[0] for a in cc.joint_values(p, N1, dtype))
    n = cc.n
    q = me.dynamicsymbols(f"q0:{n}")
    u = me.dynamicsymbols(f"u0:{n}")
    w = me.dynamicsymbols("w")
    n2 = sp.Symbol("n2")
    Nf = me.ReferenceFrame("N")
    O = me.ReferenceFrame("O")
    O.set_ang_vel(Nf, -w * O.y)
    frames, origins = [], []
    loads = []
    cm = me.Point("CM")
    cm.set_vel(Nf, 0)
    hub_origin = me.Point("P0")
    for k in range(cc.B):
        pk = cc.parent[k]
        F = O if pk is None else frames[pk]
        if pk is None:
            P = hub_origin
        else:
            h = hinge[k]
            P = origins[pk].locatenew(f"P{k}", float(h[0]) * F.x + float(h[1]) * F.y + float(h[2]) * F.z)
        for r in cc.body_rots[k]:
            a = cc.rot_axis[r]
            axis = float(a[0]) * F.x + float(a[1]) * F.y + float(a[2]) * F.z
            G = F.orientnew(f"F{r}", "Axis", [q[cc.rot_coord[r]], axis])
            j = cc.rot_coord[r]
            tau = -float(damp[j]) * u[j] - float(stiff[j]) * q[j]
            if float(damp[j]) or float(stiff[j]):
                loads += [(G, tau * axis), (F, -tau * axis)]
            F = G
        frames.append(F)
        origins.append(P)
    # mass centres from the hub origin, then from the spacecraft's mass centre
    gk = [origins[k].locatenew(f"G{k}", float(cen[k][0]) * frames[k].x + float(cen[k][1]) * frames[k].y
                               + float(cen[k][2]) * frames[k].z) for k in range(cc.B)]
    mt = float(np.sum(m))
    c = sum((float(m[k]) * gk[k].pos_from(hub_origin) for k in range(cc.B)), me.Vector(0)) / mt
    kd = {sp.diff(q[i], me.dynamicsymbols._t): u[i] for i in range(n)}
    bodies = []
    for k in range(cc.B):
        if m[k] == 0 and not np.any(Ib[k]):
            continue
        r = gk[k].pos_from(hub_origin) - c
        G = cm.locatenew(f"C{k}", r)
        G.set_vel(Nf, r.dt(Nf).subs(kd))
        Fk = frames[k]
        I = sum((float(Ib[k][i, j]) * me.outer([Fk.x, Fk.y, Fk.z][i], [Fk.x, Fk.y, Fk.z][j])
                 for i in range(3) for j in range(3) if Ib[k][i, j] != 0), me.Dyadic(0))
        bodies.append(me.RigidBody(f"B{k}", G, Fk, float(m[k]), (I, G)))
        z = O.z
        loads.append((G, float(m[k]) * n2 * (3 * r.dot(z) * z - r)))
        loads.append((Fk, 3 * n2 * z.cross(I.dot(z))))
    km = me.KanesMethod(Nf, q_ind=q, u_ind=u, kd_eqs=[sp.diff(q[i], me.dynamicsymbols._t) - u[i] for i in range(n)])
    km.kanes_equations(bodies, loads)
    wd = sp.Symbol("wd")
    ws = sp.Symbol("ws")
    qs = sp.symbols(f"qs0:{n}")
    us = sp.symbols(f"us0:{n}")
    sub = {sp.diff(w, me.dynamicsymbols._t): wd}
    sub2 = {w: ws, **dict(zip(q, qs)), **dict(zip(u, us))}
    Msym = km.mass_matrix.subs(sub).subs(sub2)
    fsym = km.forcing.subs(sub).subs(sub2)
    args = (qs, us, ws, wd, n2)
    Mf = sp.lambdify(args, Msym, modules="numpy", cse=True)
    ff = sp.lambdify(args, fsym, modules="numpy", cse=True)
    seconds = time.perf_counter() - t0

    def rhs(gamma, x, e):
        ec = 1.0 + e * np.cos(gamma)
        nu = ec * ec
        nup = -2.0 * e * np.sin(gamma) * ec  # d nu / d gamma
        qv, qp = x[:n], x[n:]
        uv = nu * qp  # dq/dtau
        M = np.asarray(Mf(qv, uv, nu, nu * nup, ec ** 3), float)
        f = np.asarray(ff(qv, uv, nu, nu * nup, ec ** 3), float).ravel()
        udot = np.linalg.solve(M, f)  # d2q/dtau2
        return np.concatenate([qp, (udot - nu * nup * qp) / (nu * nu)])

    return rhs, seconds
