"""Floquet stability of the forced periodic motion in an elliptic orbit (docs/simulate.md).

For e > 0 the equilibrium of the nonlinear equations (the contract of
:mod:`ggopt.core.analysis.simulate`) becomes a 2 pi-periodic motion in true anomaly,
the forced pitching. This module finds it by shooting with Newton's method
(the Jacobian of the shot from the variational equations, continued in e
from the circular orbit), and from the monodromy matrix Phi(2 pi) gives the
Floquet multipliers rho, the characteristic exponents lambda = ln(rho) / 2 pi
(per rad of orbit angle, comparable to the eigenvalues s of the circular
orbit: at e = 0, rho = exp(2 pi s)), t_half = ln 2 / (-ln |rho|max) orbits
and the stability (docs/model.md section 8).

The Liouville check: det Phi(2 pi) = exp(integral over the orbit of tr J),
J the Jacobian of the first-order equations, integrated alongside.

:func:`stability_chart` is the classical case: a single rigid body in pitch
(Beletsky's equation, docs/model.md section 8) over a (sigma_p, e) grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GGoptError
from .simulate import (METHODS, TWO_PI, RigidBodyEquations, _e_batch, _n_of, rhs_and_jacobian, rigid_params,
                       state_rhs)

__all__ = [
    "FloquetError",
    "Shot",
    "shoot",
    "PeriodicSolution",
    "periodic_solution",
    "Floquet",
    "floquet",
    "Chart",
    "stability_chart",
    "trace_crossings",
    "STABILITY_TOL",
    "MAX_ORBITS",
    "MAX_NFEV",
    "ELLIPTIC_E",
    "t_half_elliptic",
    "pitch_amplitude",
    "floquet_rate",
]

#: |rho| within this of 1 counts as on the unit circle (marginal), from the integration's accuracy.
STABILITY_TOL = 1e-6


#: The budget of one design's periodic solution (docs/simulate.md, "Budget"): orbits integrated in all
#: (variational shots and state-only shots alike; a design found directly takes about 12, a
#: continuation in e a few dozen) and right-hand sides per orbit (the three-axis optimum at e = 0.1
#: takes 500-900 at rtol 1e-10; 20 times more means stiff or tumbling motion: a stiff design seen
#: in an optimization needed 200,000 and more for one orbit, 16 s). A design past either is
#: "untrusted": not a verdict, the numerics gave no answer within the budget.
MAX_ORBITS = 120
MAX_NFEV = 20_000


class FloquetError(GGoptError, RuntimeError):
    """Newton's method found no periodic solution (names the e where the continuation stopped)."""


class _Ledger:
    """The orbits each of N designs has integrated, against the budget (MAX_ORBITS, MAX_NFEV).

    ``out`` marks the designs past it (untrusted); rows are indices into the N designs.
    """

    def __init__(self, N: int, max_orbits: int | None = MAX_ORBITS, max_nfev: int | None = MAX_NFEV,
                 eqs=None, params=None, progress=None):
        #: Called with the orbits integrated so far (all designs) after each batch of orbits, or None.
        self.progress = progress
        #: The compiled kernels' packed design of the N designs (packed once: about 3 ms a packing), or None.
        self.design = None
        if eqs is not None:
            from . import compiled

            if compiled.enabled():
                self.design = compiled.pack_design(eqs, params)
        self.used = np.zeros(N, np.int64)
        self.out = np.zeros(N, dtype=bool)
        self.max_orbits = np.inf if max_orbits is None else int(max_orbits)
        self.max_nfev = None if max_nfev is None else int(max_nfev)

    def designs(self, rows: np.ndarray):
        """The packed design of ``rows`` (None without one)."""
        if self.design is None:
            return None
        return tuple(np.ascontiguousarray(a[rows]) for a in self.design)

    def take(self, rows: np.ndarray) -> np.ndarray:
        """Which of ``rows`` may integrate one more orbit (the others are marked out); bool (rows.size,)."""
        full = self.used[rows] >= self.max_orbits
        self.out[rows[full]] = True
        return ~self.out[rows]

    def charge(self, rows: np.ndarray, finished: np.ndarray) -> None:
        """One orbit for each of ``rows``; the ones not ``finished`` (out of max_nfev, or failed) are out."""
        self.used[rows] += 1
        self.out[rows[~finished]] = True
        if self.progress is not None:
            self.progress(int(self.used.sum()))


@dataclass(frozen=True)
class Shot:
    """One orbit integrated with its variational equations, for N designs.

    Attributes
    ----------
    x_end : ndarray, shape (N, 2n)
        The state after 2 pi of true anomaly.
    monodromy : ndarray, shape (N, 2n, 2n)
        Phi(2 pi), the state transition matrix over one orbit.
    trace_integral : ndarray, shape (N,)
        The integral of tr J over the orbit (Liouville: det Phi = exp of it).
    samples : ndarray, shape (N, S, 2n) or None
        The states at ``S`` equally spaced anomalies over the orbit, when asked for.
    nfev : int
    """

    x_end: np.ndarray
    monodromy: np.ndarray
    trace_integral: np.ndarray
    samples: np.ndarray | None
    nfev: int


def shoot(eqs, params, x0, e, *, rtol: float = 1e-10, method: str = "DOP853", jacobian: str = "auto",
          samples: int = 0, gamma0: float = 0.0, max_nfev: int | None = None, finished: np.ndarray | None = None,
          design=None) -> Shot:
    """Integrate x and Phi over one orbit from ``x0`` (the variational equations, batched).

    Parameters
    ----------
    eqs : NonlinearEquations
    params : mapping of str to ndarray (N,)
    x0 : ndarray, shape (N, 2n)
        States (q, q') at ``gamma0`` (rad, rad/rad).
    e : float or ndarray (N,)
    rtol : float
        Relative tolerance of solve_ivp (atol = rtol * 1e-3); divided by
        sqrt(N) for the stacked batch, as in :func:`ggopt.core.analysis.simulate.simulate`.
    jacobian : {"auto", "complex", "central"}
        See :func:`ggopt.core.analysis.simulate.state_jacobian`.
    samples : int
        Also return the state at this many anomalies over the orbit.
    max_nfev : int, optional
        Right-hand sides per design at most, on the compiled path (the numpy path has no cap).
    finished : ndarray of bool (N,), optional
        Filled with the designs whose orbit finished. Given, a design that did not
        (past ``max_nfev``, or its step below the spacing of floating-point numbers)
        is a NaN row instead of an error.
    design : tuple of ndarray, optional
        The compiled kernels' packed ``params`` (:func:`ggopt.core.analysis.compiled.pack_design`), if at hand.
    """
    N = _n_of(params)
    m = 2 * eqs.n
    e = _e_batch(e, N)
    if method == "DOP853" and jacobian in ("auto", "complex"):
        from . import compiled

        cap = compiled.UNLIMITED if max_nfev is None else int(max_nfev)
        r = (compiled.shoot(eqs, params, x0, e, rtol=rtol, gamma0=gamma0, samples=samples, max_nfev=cap,
                            design=design) if compiled.enabled() else None)
        if r is not None:  # per design, its own step control (as alone), the complex-step Jacobian compiled
            x_end, mono, tr, S, status, nfev = r
            if finished is not None:
                finished[:] = status == 0
                bad = status != 0
                x_end[bad], mono[bad], tr[bad] = np.nan, np.nan, np.nan
                if S is not None:
                    S[bad] = np.nan
            elif (status != 0).any():
                raise FloquetError("the variational equations failed over one orbit: the step size fell below the "
                                   "spacing of floating-point numbers; valid: a smaller rtol or a smaller eccentricity")
            return Shot(x_end, mono, tr, S, nfev)
    fj, _ = rhs_and_jacobian(eqs, params, e, jacobian)
    size = m + m * m + 1

    def rhs(g, y):
        Y = y.reshape(N, size)
        X = Y[:, :m]
        P = Y[:, m:m + m * m].reshape(N, m, m)
        F, J = fj(g, X)
        out = np.empty_like(Y)
        out[:, :m] = F
        out[:, m:m + m * m] = (J @ P).reshape(N, m * m)
        out[:, -1] = np.trace(J, axis1=1, axis2=2)
        return out.ravel()

    y0 = np.concatenate([np.asarray(x0, float), np.broadcast_to(np.eye(m).ravel(), (N, m * m)), np.zeros((N, 1))], 1)
    t_eval = gamma0 + np.linspace(0.0, TWO_PI, samples) if samples else None
    scale = 1.0 / np.sqrt(N)
    from scipy.integrate import solve_ivp  # here: scipy.integrate costs every ggopt process ~0.3 s to import

    sol = solve_ivp(rhs, (gamma0, gamma0 + TWO_PI), y0.ravel(), method=method, rtol=rtol * scale,
                    atol=rtol * 1e-3 * scale, t_eval=t_eval, dense_output=False)
    if sol.status != 0:
        raise FloquetError(f"the variational equations failed over one orbit: {sol.message}; "
                           "valid: a smaller rtol or a smaller eccentricity")
    if finished is not None:
        finished[:] = True
    Y = sol.y[:, -1].reshape(N, size)  # at gamma0 + 2 pi (t_eval, when given, ends there)
    S = sol.y.reshape(N, size, -1)[:, :m, :].transpose(0, 2, 1) if samples else None
    return Shot(Y[:, :m], Y[:, m:m + m * m].reshape(N, m, m), Y[:, -1], S, sol.nfev)


@dataclass(frozen=True)
class PeriodicSolution:
    """The 2 pi-periodic solutions of N designs.

    Attributes
    ----------
    x0 : ndarray, shape (N, 2n)
        The periodic state at gamma = 0 (perigee); NaN where not found.
    converged : ndarray of bool, shape (N,)
    failed_at_e : ndarray, shape (N,)
        The eccentricity at which the continuation stopped (NaN where it converged).
    reached_e : ndarray, shape (N,)
        The last eccentricity with a converged solution.
    shot : Shot
        The final orbit from ``x0`` (its monodromy matrix), NaN rows where not converged.
    iterations : int
        Newton iterations in all.
    untrusted : ndarray of bool, shape (N,)
        The designs whose search ran out of the budget (``max_orbits`` orbits, or
        ``max_nfev`` right-hand sides in one orbit): no answer, not a verdict.
        They are not converged; ``failed_at_e`` is the e being solved when it ran out.
    orbits : ndarray of int, shape (N,)
        Orbits integrated per design.
    """

    x0: np.ndarray
    converged: np.ndarray
    failed_at_e: np.ndarray
    reached_e: np.ndarray
    shot: Shot
    iterations: int
    untrusted: np.ndarray | None = None
    orbits: np.ndarray | None = None


def _ledger_rows(ledger, rows, N, eqs=None, params=None):
    """The ledger and the rows of a batch of N designs in it (a fresh unlimited ledger when none is given)."""
    if ledger is None:
        return _Ledger(N, None, None, eqs, params), np.arange(N)
    return ledger, np.asarray(rows if rows is not None else np.arange(N), dtype=np.int64)


def _charged_shot(eqs, params, x, e, sel, ledger, rows, *, rtol, method="DOP853", jacobian="auto", samples=0) -> Shot:
    """A variational shot of the designs ``sel`` allows (the others NaN rows), charged to the ledger.

    Parameters
    ----------
    sel : ndarray of bool, shape (N,)
        The designs that need the orbit; those past the budget are left NaN (and marked out).
    ledger : _Ledger
    rows : ndarray of int, shape (N,)
        The designs' rows in the ledger.

    Returns
    -------
    Shot
        Of all N designs; NaN where not shot or not finished.
    """
    N, m = x.shape
    sel = sel.copy()
    idx = np.flatnonzero(sel)
    sel[idx] = ledger.take(rows[idx])
    idx = np.flatnonzero(sel)
    S = np.full((N, samples, m), np.nan) if samples else None
    x_end, P, T = np.full((N, m), np.nan), np.full((N, m, m), np.nan), np.full(N, np.nan)
    nfev = 0
    if idx.size:
        done = np.zeros(idx.size, dtype=bool)
        sh = shoot(eqs, _sub(params, idx) if idx.size < N else params, x[idx], e[idx], rtol=rtol, method=method,
                   jacobian=jacobian, samples=samples, max_nfev=ledger.max_nfev, finished=done,
                   design=ledger.designs(rows[idx]))
        ledger.charge(rows[idx], done)
        x_end[idx], P[idx], T[idx], nfev = sh.x_end, sh.monodromy, sh.trace_integral, sh.nfev
        if samples:
            S[idx] = sh.samples
    return Shot(x_end, P, T, S, nfev)


def _state_residual(eqs, params, x, e, act, ledger, rows, *, rtol):
    """r = x(2 pi; x) - x of the designs ``act`` (int) by state-only orbits, charged; NaN where not finished."""
    from . import compiled

    cap = compiled.UNLIMITED if ledger.max_nfev is None else ledger.max_nfev
    Y, status = compiled.integrate(eqs, _sub(params, act) if act.size < x.shape[0] else params, x[act], e[act],
                                   np.array([0.0, TWO_PI]), rtol=rtol, atol=rtol * 1e-3, max_nfev=cap,
                                   design=ledger.designs(rows[act]))[:2]
    ledger.charge(rows[act], status == 0)
    return np.where((status == 0)[:, None], Y[:, -1] - x[act], np.nan)


#: The tolerance of the chord's first variational shot (its Phi(2 pi) steers the iterations only; about a
#: third of the steps of rtol 1e-10). The residual, the convergence and the final monodromy are at rtol.
CHORD_RTOL = 1e-6


def _chord(eqs, params, x, e, *, rtol, tol, max_iter, samples, ledger=None, rows=None):
    """The chord method on r(x) = x(2 pi; x) - x with the compiled kernels; None without them.

    One shot with the variational equations at CHORD_RTOL gives Phi(2 pi) at the start, a state-only
    orbit at rtol the residual there; the
    iterations then reuse (Phi - I)^-1 and integrate the state alone (about a
    twentieth of a variational shot) for the designs not yet converged; the last
    shot, from the converged states, is a variational one again (the monodromy
    of the solution). Designs the chord leaves unconverged go to Newton's method.
    Every orbit is charged to ``ledger`` (rows ``rows``); a design past the budget stops.
    After each state-only orbit Broyden's update improves (Phi - I)^-1 (the secant of the last
    step), so the iterations converge faster than the plain chord's linear rate.

    Returns
    -------
    x, converged, shot, iterations (as :func:`_newton`) or None.
    """
    from . import compiled

    N, m = x.shape
    ledger, rows = _ledger_rows(ledger, rows, N, eqs, params)
    if not compiled.enabled() or compiled.tree_of(eqs) is None or ledger.design is None:
        return None
    x = x.copy()
    # Phi only steers the iterations (the solution is where the residual, at rtol, vanishes): a loose shot
    first = _charged_shot(eqs, params, x, e, np.ones(N, dtype=bool), ledger, rows, rtol=max(rtol, CHORD_RTOL))
    phi = first.monodromy
    r = np.full((N, m), np.nan)
    act = np.flatnonzero(~ledger.out[rows])
    if act.size:
        act = act[ledger.take(rows[act])]
    if act.size:
        r[act] = _state_residual(eqs, params, x, e, act, ledger, rows, rtol=rtol)
    conv = np.max(np.abs(r), axis=1) <= tol * (1.0 + np.max(np.abs(x), axis=1))
    with np.errstate(all="ignore"):
        A = phi - np.eye(m)
        A[~np.isfinite(A).all(axis=(1, 2))] = np.eye(m)
        try:
            Ainv = np.linalg.inv(A)
        except np.linalg.LinAlgError:
            return None
    it = 1
    while it < max_iter:
        act = np.flatnonzero(~conv & ~ledger.out[rows])
        if act.size:
            act = act[ledger.take(rows[act])]
        if not act.size:
            break
        dx = -np.einsum("nij,nj->ni", Ainv[act], r[act])
        dx[~np.isfinite(dx).all(axis=1)] = 0.0
        big = np.max(np.abs(dx), axis=1)
        dx *= np.minimum(1.0, 0.5 / np.maximum(big, 1e-300))[:, None]
        x[act] += dx
        it += 1
        r_old = r[act].copy()
        r[act] = _state_residual(eqs, params, x, e, act, ledger, rows, rtol=rtol)
        # Broyden's good update of the inverse (Sherman-Morrison): H += (s - H y) s^T H / (s^T H y)
        y = r[act] - r_old
        H = Ainv[act]
        Hy = np.einsum("nij,nj->ni", H, y)
        sH = np.einsum("ni,nij->nj", dx, H)
        den = np.einsum("ni,ni->n", dx, Hy)
        good = np.isfinite(den) & (np.abs(den) > 1e-300) & np.isfinite(y).all(axis=1)
        upd = (dx - Hy)[:, :, None] * sH[:, None, :] / np.where(good, den, 1.0)[:, None, None]
        Ainv[act[good]] = H[good] + upd[good]
        conv[act] = np.max(np.abs(r[act]), axis=1) <= tol * (1.0 + np.max(np.abs(x[act]), axis=1))
    rest = np.flatnonzero(~conv & ~ledger.out[rows])
    if rest.size:
        xr, cr, _, itr = _newton(eqs, _sub(params, rest), x[rest], e[rest], rtol=rtol, method="DOP853",
                                 jacobian="auto", tol=tol, max_iter=max_iter, samples=0, chord=False,
                                 ledger=ledger, rows=rows[rest])
        x[rest], conv[rest] = xr, cr
        it += itr
    shot = _charged_shot(eqs, params, x, e, ~ledger.out[rows], ledger, rows, rtol=rtol, samples=samples)
    conv &= ~ledger.out[rows]
    return x, conv, shot, it + 1


def _newton(eqs, params, x, e, *, rtol, method, jacobian, tol, max_iter, samples=0, chord=True, ledger=None,
            rows=None):
    """Newton on r(x) = x(2 pi; x) - x for a batch; returns x, converged, shot, iterations.

    With the compiled kernels (DOP853, complex-step Jacobian) the chord method
    (:func:`_chord`) runs instead, Newton only where it does not converge.
    Every orbit is charged to ``ledger`` (rows ``rows`` in it); a design past
    the budget stops there, not converged (``ledger.out``).
    """
    e = np.asarray(e, float)
    N = x.shape[0]
    ledger, rows = _ledger_rows(ledger, rows, N, eqs, params)
    if chord and method == "DOP853" and jacobian in ("auto", "complex"):
        out = _chord(eqs, params, x, e, rtol=rtol, tol=tol, max_iter=max_iter, samples=samples, ledger=ledger,
                     rows=rows)
        if out is not None:
            return out
    e = np.broadcast_to(e, (N,))
    m = x.shape[1]
    conv = np.zeros(N, dtype=bool)
    it = 0
    keep = _charged_shot(eqs, params, x, e, np.zeros(N, dtype=bool), ledger, rows, samples=samples, rtol=rtol)
    for it in range(1, max_iter + 1):
        # the converged designs keep their last shot (from their converged state): only the others fly
        todo = ~conv & ~ledger.out[rows]
        sh = _charged_shot(eqs, params, x, e, todo, ledger, rows, rtol=rtol, method=method, jacobian=jacobian,
                           samples=samples)
        keep = _merge_shots(keep, sh, todo)
        r = keep.x_end - x
        err = np.max(np.abs(r), axis=1)
        conv = err <= tol * (1.0 + np.max(np.abs(x), axis=1))
        if conv.all():
            break
        A = keep.monodromy - np.eye(m)
        with np.errstate(all="ignore"):
            A[~np.isfinite(A).all(axis=(1, 2))] = np.eye(m)
            try:
                dx = np.linalg.solve(A, -r[..., None])[..., 0]
            except np.linalg.LinAlgError:
                dx = np.stack([np.linalg.lstsq(a, -ri, rcond=None)[0] for a, ri in zip(A, r)])
        bad = ~np.isfinite(dx).all(axis=1) | ~np.isfinite(x).all(axis=1)
        dx[bad] = 0.0
        # a damped step: never move more than 0.5 rad in one iteration
        big = np.max(np.abs(dx), axis=1)
        dx *= np.minimum(1.0, 0.5 / np.maximum(big, 1e-300))[:, None]
        x = np.where(conv[:, None], x, x + dx)
        if bad.any() and (bad & ~conv).all():
            break
    return x, conv & ~ledger.out[rows], keep, it


def _merge_shots(old: Shot, new: Shot, rows: np.ndarray) -> Shot:
    """``old`` with the designs ``rows`` (bool) replaced by ``new``'s."""
    S = None if old.samples is None else np.where(rows[:, None, None], new.samples, old.samples)
    return Shot(np.where(rows[:, None], new.x_end, old.x_end), np.where(rows[:, None, None], new.monodromy, old.monodromy),
                np.where(rows, new.trace_integral, old.trace_integral), S, old.nfev + new.nfev)


def _sub(params, idx):
    return {k: np.atleast_1d(np.asarray(v))[idx] for k, v in params.items()}


#: States sampled over the final orbit of each periodic solution (the pitch amplitude's resolution).
_SAMPLES = 721


def _empty_record(N: int, m: int) -> dict:
    """A record of the final orbit of N designs, NaN until a converged shot fills it.

    Parameters
    ----------
    N : int
        Designs.
    m : int
        State size, 2n.

    Returns
    -------
    dict
        ``x_end`` (N, m), ``P`` (N, m, m), ``T`` (N,), ``S`` (N, _SAMPLES, m),
        ``have`` (N,) bool and ``nfev`` int, the fields of :class:`Shot`.
    """
    return {"x_end": np.full((N, m), np.nan), "P": np.full((N, m, m), np.nan), "T": np.full(N, np.nan),
            "S": np.full((N, _SAMPLES, m), np.nan), "have": np.zeros(N, dtype=bool), "nfev": 0}


def _circular_start(eqs, params, x, at_rest: bool, *, rtol, method, jacobian, tol, max_iter, ledger=None):
    """The periodic solution at e = 0 (the circular orbit's equilibrium, or trim), from ``x``.

    Rest needs no Newton where the forces vanish there (an equilibrium is a
    periodic solution of any period); the other designs get Newton's method.

    Parameters
    ----------
    eqs : NonlinearEquations
    params : mapping of str to ndarray (N,)
    x : ndarray, shape (N, 2n)
        The start (rad, rad/rad); updated in place where Newton converges.
    at_rest : bool
        ``x`` is rest (no guess was given): test the forces there first.
    rtol, method, jacobian, tol, max_iter
        As :func:`periodic_solution`.
    ledger : _Ledger, optional
        The budget of the N designs.

    Returns
    -------
    x : ndarray, shape (N, 2n)
    converged : ndarray of bool, shape (N,)
    iterations : int
        Newton iterations.
    """
    N = x.shape[0]
    conv = np.zeros(N, dtype=bool)
    if at_rest:
        f0 = state_rhs(eqs, params, np.zeros(N))(0.0, x)
        conv = np.max(np.abs(f0), axis=1) <= 1e-12
    iters = 0
    if not conv.all():
        todo = np.flatnonzero(~conv)
        xs, c0, _, iters = _newton(eqs, _sub(params, todo), x[todo], np.zeros(todo.size), rtol=rtol, method=method,
                                   jacobian=jacobian, tol=tol, max_iter=max_iter, ledger=ledger,
                                   rows=None if ledger is None else todo)
        x[todo[c0]] = xs[c0]
        conv[todo[c0]] = True
    return x, conv, iters


def _secant_guess(x, x_prev, frac, f_prev, active, nxt):
    """The predictor of the next continuation step, from the last two converged steps.

    Parameters
    ----------
    x, x_prev : ndarray, shape (N, 2n)
        The last and the previous converged periodic states.
    frac, f_prev : ndarray, shape (N,)
        Their continuation parameters (e = frac * target).
    active : ndarray of int
        The designs being continued.
    nxt : ndarray, shape (active.size,)
        The continuation parameter of the next step.

    Returns
    -------
    ndarray, shape (active.size, 2n)
        The secant extrapolation (the last state where there is one step only).
    """
    df = frac[active] - f_prev[active]
    slope = np.where(df[:, None] > 0, (x[active] - x_prev[active]) / np.where(df > 0, df, 1.0)[:, None], 0.0)
    return x[active] + slope * (nxt - frac[active])[:, None]


def _continuation_newton(eqs, params, guess, e_next, final, fin, rows, *, rtol, tol, loose_rtol, loose_tol,
                         method, jacobian, max_iter, ledger=None):
    """Newton at one continuation step: exact (and sampled) at the target, looser before it.

    Parameters
    ----------
    eqs : NonlinearEquations
    params : mapping of str to ndarray (N,)
    guess : ndarray, shape (A, 2n)
        The predicted states of the A active designs.
    e_next : ndarray, shape (A,)
        Their eccentricities at this step.
    final : ndarray of bool, shape (A,)
        The step reaches the design's target eccentricity.
    fin : dict
        The final-orbit record (:func:`_empty_record`); filled in place for the
        final steps that converged, whose last shot started from the converged states.
    rows : ndarray of int, shape (A,)
        The active designs' rows in ``params`` and ``fin``.
    rtol, tol : float
        The tolerances at the target (:func:`periodic_solution`).
    loose_rtol, loose_tol : float
        The tolerances of the intermediate steps.
    method, jacobian, max_iter
        As :func:`periodic_solution`.
    ledger : _Ledger, optional
        The budget of the designs (``rows`` index it).

    Returns
    -------
    xs : ndarray, shape (A, 2n)
    converged : ndarray of bool, shape (A,)
    iterations : int
    """
    c = np.zeros(rows.size, dtype=bool)
    xs = guess.copy()
    iters = 0
    for sel, rt, tl, ns in ((final, rtol, tol, _SAMPLES), (~final, loose_rtol, loose_tol, 0)):
        if sel.any():
            xi, ci, sh, it = _newton(eqs, _sub(params, rows[sel]), guess[sel], e_next[sel], rtol=rt, method=method,
                                     jacobian=jacobian, tol=tl, max_iter=max_iter, samples=ns, ledger=ledger,
                                     rows=None if ledger is None else rows[sel])
            xs[sel], c[sel] = xi, ci
            iters += it
            if ns and ci.any():  # the last shot started from the converged states: keep it
                kept = rows[sel][ci]
                fin["x_end"][kept], fin["P"][kept] = sh.x_end[ci], sh.monodromy[ci]
                fin["T"][kept], fin["S"][kept] = sh.trace_integral[ci], sh.samples[ci]
                fin["have"][kept] = True
                fin["nfev"] += sh.nfev
    return xs, c, iters


def _continue_in_e(eqs, params, x, conv, target, fin, *, step, min_step, rtol, method, jacobian, tol, max_iter,
                   ledger=None):
    """Continue the converged e = 0 solutions to each design's target eccentricity.

    The step in e grows by 1.5 after a converged step (up to ``step``) and is
    halved after a failure; a design fails when its step falls below ``min_step``.

    Parameters
    ----------
    eqs : NonlinearEquations
    params : mapping of str to ndarray (N,)
    x : ndarray, shape (N, 2n)
        The periodic states at e = 0 (rad, rad/rad); updated in place.
    conv : ndarray of bool, shape (N,)
        Where the e = 0 solution converged (the others are not continued).
    target : ndarray, shape (N,)
        The target eccentricities.
    fin : dict
        The final-orbit record (:func:`_empty_record`), filled in place.
    step, min_step, rtol, method, jacobian, tol, max_iter
        As :func:`periodic_solution`.
    ledger : _Ledger, optional
        The budget of the N designs: a design past it stops (failed at the e it was solving).

    Returns
    -------
    x : ndarray, shape (N, 2n)
        The last converged state of each design.
    frac : ndarray, shape (N,)
        The continuation parameter reached: e = frac * target.
    failed : ndarray, shape (N,)
        The eccentricity where the continuation stopped (NaN where it did not).
    done : ndarray of bool, shape (N,)
        The design reached its target.
    iterations : int
    """
    N = x.shape[0]
    frac = np.zeros(N)  # the continuation parameter: e_i = frac_i * target_i
    failed = np.where(conv, np.nan, 0.0)
    h = np.where(target > 0, np.minimum(1.0, step / np.maximum(target, 1e-300)), 1.0)
    hmax = h.copy()
    done = conv & (target == 0)
    active = np.flatnonzero(conv & ~done)
    x_prev, f_prev = x.copy(), frac.copy()
    # intermediate steps need not be exact: a looser integration, polished at the target
    loose_rtol, loose_tol = max(rtol, 1e-8), max(tol, 1e-7)
    iters = 0
    while active.size:
        nxt = np.minimum(1.0, frac[active] + h[active])
        guess = _secant_guess(x, x_prev, frac, f_prev, active, nxt)
        xs, c, it = _continuation_newton(eqs, params, guess, nxt * target[active], nxt >= 1.0, fin, active,
                                         rtol=rtol, tol=tol, loose_rtol=loose_rtol, loose_tol=loose_tol,
                                         method=method, jacobian=jacobian, max_iter=max_iter, ledger=ledger)
        iters += it
        ok, no = active[c], active[~c]
        x_prev[ok], f_prev[ok] = x[ok], frac[ok]
        x[ok], frac[ok] = xs[c], nxt[c]
        h[ok] = np.minimum(hmax[ok], 1.5 * h[ok])
        h[no] *= 0.5
        dead = no[h[no] * target[no] < min_step]
        failed[dead] = np.minimum(1.0, frac[dead] + 2.0 * h[dead]) * target[dead]
        if ledger is not None:  # out of the budget: stopped at the e it was solving
            spent = np.flatnonzero(ledger.out[active] & ~c)
            failed[active[spent]] = nxt[spent] * target[active[spent]]
        done |= frac >= 1.0
        active = np.flatnonzero(~done & ~np.isfinite(failed))
    return x, frac, failed, done, iters


def _linear_start(eqs, params, x, conv, target, fin, *, rtol, tol, method, jacobian, max_iter, ledger=None):
    """Newton at the target e from the equilibrium plus the linear forced motion (docs/model.md section 3).

    Parameters
    ----------
    eqs : NonlinearEquations
    params : mapping of str to ndarray (N,)
    x : ndarray, shape (N, 2n)
        The circular orbit's periodic states (rest or trim).
    conv : ndarray of bool, shape (N,)
        Where ``x`` is one.
    target : ndarray, shape (N,)
        The eccentricities.
    fin : dict
        The final-orbit record (:func:`_empty_record`), filled in place where Newton converged.
    rtol, tol, method, jacobian, max_iter
        As :func:`periodic_solution`.
    ledger : _Ledger, optional
        The budget of the N designs.

    Returns
    -------
    x : ndarray, shape (N, 2n)
        Updated where Newton converged.
    direct : ndarray of bool, shape (N,)
        The designs solved at their target (the others need the continuation).
    iterations : int
    """
    N = x.shape[0]
    rows = np.flatnonzero(conv & (target > 0))
    direct = np.zeros(N, dtype=bool)
    if not rows.size:
        return x, direct, 0
    sub = _sub(params, rows)
    with np.errstate(all="ignore"):
        Q = eqs.linearize(sub).forced()  # q = e Im(Q e^{i gamma}): at gamma = 0, q = e Im Q, q' = e Re Q
    ok = np.isfinite(Q).all(axis=1)
    rows, Q = rows[ok], Q[ok]
    if not rows.size:
        return x, direct, 0
    guess = x[rows] + target[rows, None] * np.concatenate([Q.imag, Q.real], axis=1)
    xs, c, it = _continuation_newton(eqs, params, guess, target[rows], np.ones(rows.size, dtype=bool), fin, rows,
                                     rtol=rtol, tol=tol, loose_rtol=rtol, loose_tol=tol, method=method,
                                     jacobian=jacobian, max_iter=max_iter, ledger=ledger)
    x = x.copy()
    x[rows[c]] = xs[c]
    direct[rows[c]] = True
    return x, direct, it


def _no_solution_error(conv, failed, reached, ledger=None) -> FloquetError:
    """The error naming the first design without a periodic solution and where its continuation stopped.

    Parameters
    ----------
    conv : ndarray of bool, shape (N,)
        Where a periodic solution was found (not all).
    failed, reached : ndarray, shape (N,)
        The eccentricity where Newton failed and the last one it converged at.
    ledger : _Ledger, optional
        The budget: a design past it is named as untrusted, not as without a solution.

    Returns
    -------
    FloquetError
    """
    i = int(np.argmax(~conv))
    row = f" (design {i})" if conv.size > 1 else ""
    if ledger is not None and ledger.out[i]:
        return FloquetError(
            f"periodic solution not found within the budget{row} ({ledger.used[i]} orbits integrated, at most "
            f"{ledger.max_orbits} in all and {ledger.max_nfev} right-hand sides per orbit; stiff or tumbling motion "
            f"near e = {failed[i]:.6g}): untrusted, not a verdict; valid: a larger max_orbits/max_nfev, or a design "
            "away from the resonance")
    return FloquetError(
        f"no periodic solution found{row}: Newton failed at e = {failed[i]:.6g}, continued from e = 0 "
        f"to e = {reached[i]:.6g}; valid: an eccentricity below {reached[i]:.6g} for this design"
        " (or a design away from the resonance)")


def _final_shot(eqs, params, xs, conv, target, fin, *, rtol, method, jacobian, ledger) -> Shot:
    """The final orbit of every design from its periodic state: the record, completed.

    Parameters
    ----------
    eqs : NonlinearEquations
    params : mapping of str to ndarray (N,)
    xs : ndarray, shape (N, 2n)
        The periodic states (NaN where not converged).
    conv : ndarray of bool, shape (N,)
    target : ndarray, shape (N,)
        The eccentricities.
    fin : dict
        The final-orbit record (:func:`_empty_record`); completed in place.
    rtol, method, jacobian
        As :func:`periodic_solution`.
    ledger : _Ledger
        The budget of the N designs; ``conv`` is cleared in place where this orbit ran out of it.

    Returns
    -------
    Shot
        NaN rows where not converged.
    """
    need = conv & ~fin["have"]  # e = 0 targets (rest), or a final step converged before sampling
    if need.any():
        idx = np.flatnonzero(need)
        sh = _charged_shot(eqs, _sub(params, idx), xs[idx], target[idx], np.ones(idx.size, dtype=bool), ledger, idx,
                           rtol=rtol, method=method, jacobian=jacobian, samples=_SAMPLES)
        fin["x_end"][need], fin["P"][need], fin["T"][need], fin["S"][need] = (
            sh.x_end, sh.monodromy, sh.trace_integral, sh.samples)
        fin["nfev"] += sh.nfev
        conv &= ~ledger.out
    bad = ~conv
    fin["x_end"][bad], fin["P"][bad], fin["T"][bad], fin["S"][bad] = np.nan, np.nan, np.nan, np.nan
    return Shot(fin["x_end"], fin["P"], fin["T"], fin["S"], fin["nfev"])


def periodic_solution(eqs, params, e, *, x_guess=None, step: float = 0.05, min_step: float = 1e-3,
                      rtol: float = 1e-10, method: str = "DOP853", jacobian: str = "auto",
                      tol: float = 1e-9, max_iter: int = 12, strict: bool = False,
                      start: str = "linear", max_orbits: int | None = MAX_ORBITS,
                      max_nfev: int | None = MAX_NFEV, progress=None) -> PeriodicSolution:
    """The 2 pi-periodic solution by shooting with Newton (from the linear forced motion, else continued in e).

    Parameters
    ----------
    eqs : NonlinearEquations
    params : mapping of str to ndarray (N,)
    e : float or ndarray (N,)
        Target eccentricity of each design, 0 <= e < 1.
    x_guess : ndarray (N, 2n), optional
        The start at e = 0 (default rest, q = 0: the circular orbit's equilibrium).
    step : float
        Continuation step in e (halved on a Newton failure down to ``min_step``).
    min_step : float
        The smallest continuation step in e; below it the design has failed.
    rtol : float
        Relative tolerance of the shots (:func:`shoot`) at the target e.
    method : {"DOP853", "Radau"}
        solve_ivp's integrator.
    jacobian : {"auto", "complex", "central"}
        See :func:`ggopt.core.analysis.simulate.state_jacobian`.
    tol : float
        Newton converges when max |x(2 pi) - x(0)| <= tol (1 + max |x|) (rad).
    max_iter : int
        Newton iterations per continuation step.
    strict : bool
        Raise :class:`FloquetError` (naming the eccentricity where the
        continuation failed) instead of returning converged False.
    start : {"linear", "continuation"}
        ``"linear"``: Newton at the target e from the circular orbit's
        equilibrium plus the first-order forced motion e Im(Q e^{i gamma})
        of the linearization (docs/model.md section 3); the continuation in e
        from 0 only for the designs where that Newton fails.
        ``"continuation"``: the continuation for every design.
    max_orbits, max_nfev : int or None
        The budget per design (:data:`MAX_ORBITS`, :data:`MAX_NFEV`; None: none): orbits
        integrated in all, and right-hand sides in one orbit (the compiled path). A design
        past it is ``untrusted`` and not converged (with ``strict``, an error).
    progress : callable, optional
        Called with the number of orbits integrated so far (every design) after each batch of
        orbits (the CLI's progress line).

    Returns
    -------
    PeriodicSolution
    """
    if method not in METHODS:
        raise FloquetError(f"method = {method!r} is not known; valid: {', '.join(METHODS)}")
    if start not in ("linear", "continuation"):
        raise FloquetError(f"start = {start!r} is not known; valid: linear, continuation")
    N = _n_of(params)
    m = 2 * eqs.n
    target = _e_batch(e, N)
    x = np.zeros((N, m)) if x_guess is None else np.array(x_guess, float).reshape(N, m)
    ledger = _Ledger(N, max_orbits, max_nfev, eqs, params, progress)
    newton = {"rtol": rtol, "method": method, "jacobian": jacobian, "tol": tol, "max_iter": max_iter, "ledger": ledger}
    x, conv, iters0 = _circular_start(eqs, params, x, x_guess is None, **newton)
    fin = _empty_record(N, m)
    direct = np.zeros(N, dtype=bool)
    iters1 = 0
    if start == "linear" and x_guess is None:
        x, direct, iters1 = _linear_start(eqs, params, x, conv, target, fin, **newton)
    spent_linear = conv & ledger.out  # the circular start converged, the linear start ran out of the budget
    x, frac, failed, done, iters = _continue_in_e(eqs, params, x, conv & ~direct & ~ledger.out, target, fin,
                                                  step=step, min_step=min_step, **newton)
    frac = np.where(direct, 1.0, frac)
    failed = np.where(direct, np.nan, failed)
    done = done | direct
    iters += iters1
    failed = np.where(spent_linear, target, failed)  # out of the budget at the linear start: at the target
    conv = done & ~np.isfinite(failed) & ~ledger.out
    reached = frac * target
    if strict and not conv.all():
        raise _no_solution_error(conv, failed, reached, ledger)
    xs = np.where(conv[:, None], x, np.nan)
    shot = _final_shot(eqs, params, xs, conv, target, fin, rtol=rtol, method=method, jacobian=jacobian, ledger=ledger)
    if strict and not conv.all():
        raise _no_solution_error(conv, failed, reached, ledger)
    xs = np.where(conv[:, None], xs, np.nan)
    return PeriodicSolution(xs, conv, failed, reached, shot, iters0 + iters, ledger.out.copy(), ledger.used.copy())


@dataclass(frozen=True)
class Floquet:
    """Floquet analysis of N designs' periodic motion (docs/model.md section 8).

    Attributes
    ----------
    coordinates : tuple of str
    e : ndarray (N,)
    periodic : PeriodicSolution
    multipliers : ndarray, shape (N, 2n), complex
        Eigenvalues of the monodromy matrix, largest |rho| first.
    exponents : ndarray, shape (N, 2n), complex
        ln(rho) / 2 pi per rad of orbit angle (Im on the principal branch, |Im| <= 1/2).
    t_half : ndarray (N,)
        ln 2 / (-ln |rho|max) orbits; inf unless |rho|max < 1 - STABILITY_TOL.
    stability : ndarray of str (N,)
        ``"stable"`` (every |rho| < 1), ``"marginal"`` (the largest on the
        unit circle, within STABILITY_TOL), ``"unstable"``, ``"none"`` (no periodic solution
        found), or ``"untrusted"`` (the search ran out of its budget: no verdict,
        :attr:`PeriodicSolution.untrusted`).
    det, liouville : ndarray (N,)
        det Phi and exp(integral of tr J): equal up to the integration error.
    pitch_amplitude : ndarray (N,)
        Half the peak-to-peak hub pitch (theta) over the periodic orbit, rad (NaN without theta).
    """

    coordinates: tuple[str, ...]
    e: np.ndarray
    periodic: PeriodicSolution
    multipliers: np.ndarray
    exponents: np.ndarray
    t_half: np.ndarray
    stability: np.ndarray
    det: np.ndarray
    liouville: np.ndarray
    pitch_amplitude: np.ndarray

    @property
    def max_abs(self) -> np.ndarray:
        """|rho|max per design (N,)."""
        return np.abs(self.multipliers[:, 0])


def floquet(eqs, params, e, **kw) -> Floquet:
    """Periodic solution, monodromy, multipliers, exponents, t_half and stability of N designs.

    Parameters
    ----------
    eqs : NonlinearEquations
    params : mapping of str to ndarray (N,)
    e : float or ndarray (N,)
        0 <= e < 1. At e = 0 the periodic solution is the equilibrium and the
        multipliers are exp(2 pi s) of the circular orbit's eigenvalues s.
    **kw
        Passed to :func:`periodic_solution` (``strict``, ``rtol``, ``step``...).

    Returns
    -------
    Floquet
    """
    ps = periodic_solution(eqs, params, e, **kw)
    N = ps.x0.shape[0]
    m = ps.x0.shape[1]
    rho = np.full((N, m), np.nan + 0j)
    ok = ps.converged
    if ok.any():
        r = np.linalg.eigvals(ps.shot.monodromy[ok])
        order = np.argsort(-np.abs(r), axis=1, kind="stable")
        rho[ok] = np.take_along_axis(r, order, 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.log(rho) / TWO_PI
        top = np.abs(rho[:, 0])
        th = np.where(top < 1.0 - STABILITY_TOL, np.log(2.0) / (-np.log(top)), np.inf)
    stab = np.full(N, "none", dtype=object)
    stab[ok & (top < 1 - STABILITY_TOL)] = "stable"
    stab[ok & (np.abs(top - 1) <= STABILITY_TOL)] = "marginal"
    stab[ok & (top > 1 + STABILITY_TOL)] = "unstable"
    if ps.untrusted is not None:
        stab[ps.untrusted] = "untrusted"
    th = np.where(ok, th, np.nan)
    det = np.full(N, np.nan)
    if ok.any():
        det[ok] = np.real(np.linalg.det(ps.shot.monodromy[ok]))
    amp = np.full(N, np.nan)
    coords = tuple(eqs.coordinates)
    if "theta" in coords and ps.shot.samples is not None:
        th_s = ps.shot.samples[:, :, coords.index("theta")]
        amp = 0.5 * (np.max(th_s, axis=1) - np.min(th_s, axis=1))
    return Floquet(coords, _e_batch(e, N), ps, rho, lam, th, stab, det, np.exp(ps.shot.trace_integral), amp)


@dataclass(frozen=True)
class Chart:
    """The rigid-body pitch stability chart over a (sigma_p, e) grid.

    Attributes
    ----------
    sigma : ndarray (S,)
        sigma_p = (A - C) / B.
    e : ndarray (E,)
    trace : ndarray (S, E)
        tr Phi(2 pi) of the odd periodic solution; NaN where the continuation found none.
    stable : ndarray of bool (S, E)
        |tr| <= 2 (the multipliers on the unit circle: Beletsky's equation is area-preserving).
    amplitude : ndarray (S, E)
        The periodic solution's pitch amplitude, rad.
    """

    sigma: np.ndarray
    e: np.ndarray
    trace: np.ndarray
    stable: np.ndarray
    amplitude: np.ndarray


def stability_chart(sigma, e, *, rtol: float = 1e-9, tol: float = 1e-8) -> Chart:
    """Batched Floquet of Beletsky's equation (docs/model.md section 8) over sigma_p x e.

    One continuation in e along the grid for every sigma_p at once: at each
    e of ``e`` (sorted, from 0) Newton starts from the previous solution. A
    sigma_p whose Newton fails (near a resonance, e.g. 3 sigma_p = 1 of the
    first-order theory) is NaN from that e on.

    Parameters
    ----------
    sigma : array (S,)
        sigma_p values, > 0.
    e : array (E,)
        Eccentricities, 0 <= e < 1, ascending.
    """
    sigma = np.atleast_1d(np.asarray(sigma, float))
    e = np.atleast_1d(np.asarray(e, float))
    _e_batch(e, e.size)
    if np.any(np.diff(e) <= 0):
        raise FloquetError("the chart's eccentricities must be strictly ascending; valid: sorted, distinct")
    eqs = RigidBodyEquations("pitch")
    S, E = sigma.size, e.size
    trace = np.full((S, E), np.nan)
    amp = np.full((S, E), np.nan)
    x = np.zeros((S, 2))
    alive = np.ones(S, dtype=bool)
    for j, ej in enumerate(e):
        idx = np.flatnonzero(alive)
        if not idx.size:
            break
        p = rigid_params(1.0 + sigma[idx], 1.0, 1.0)
        xs, conv, shot, _ = _newton(eqs, p, x[idx], ej, rtol=rtol, method="DOP853", jacobian="auto",
                                    tol=tol, max_iter=10, samples=181)
        alive[idx[~conv]] = False
        good = idx[conv]
        x[good] = xs[conv]
        if good.size:  # the last shot started from the converged states
            trace[good, j] = np.trace(shot.monodromy[conv], axis1=1, axis2=2)
            th = shot.samples[conv][:, :, 0]
            amp[good, j] = 0.5 * (th.max(axis=1) - th.min(axis=1))
    stable = np.abs(trace) <= 2.0
    return Chart(sigma, e, trace, stable, amp)


# -- the exact-orbit figures of an Evaluation (the objectives of ggopt.core.objectives.elliptic) --------

#: The eccentricity of the registered objectives (ggopt.core.objectives.elliptic): the paper's example,
#: 100 miles between apogee and perigee of a low orbit (docs/model.md section 3's discussion of Fig. 7).
ELLIPTIC_E = 0.012


def _floquet_of(ev, e):
    """The Floquet analysis of an evaluation's designs, cached on it per e (both objectives share it)."""
    from .simulate import group_equations

    def compute():
        eqs, p = group_equations(ev.group, ev.params, spacecraft=ev.spacecraft)
        return floquet(eqs, p, e, max_orbits=MAX_ORBITS, max_nfev=MAX_NFEV)  # the budget as set at call time

    return ev.once(("floquet", e), compute)


def t_half_elliptic(ev, e: float = ELLIPTIC_E) -> np.ndarray:
    """t_half (orbits) of the periodic motion in an exact orbit of eccentricity e, from Floquet, (N,).

    Parameters
    ----------
    ev : Evaluation
        N designs of a group (only ``ev.group`` and ``ev.params`` are used).
    e : float
        Eccentricity, 0 <= e < 1.

    Returns
    -------
    ndarray (N,)
        ln 2 / (-ln |rho|max); inf where the periodic motion is not
        asymptotically stable or the continuation found none; NaN where the
        search ran out of its budget (untrusted: no value, not a verdict).
    """
    fl = _floquet_of(ev, e)
    return np.where(fl.stability == "untrusted", np.nan, np.where(np.isfinite(fl.t_half), fl.t_half, np.inf))


def pitch_amplitude(ev, e: float = ELLIPTIC_E) -> np.ndarray:
    """Half the peak-to-peak body pitch of the periodic motion at eccentricity e, degrees, (N,).

    The nonlinear counterpart of ``forced_pitch`` times e (which is rad per
    unit e, first order). inf where no stable periodic motion was found; NaN
    where the search ran out of its budget (untrusted).

    Parameters
    ----------
    ev : Evaluation
        N designs of the longitudinal or three-axis group.
    e : float
        Eccentricity, 0 <= e < 1 (0: the equilibrium, amplitude 0).
    """
    fl = _floquet_of(ev, e)
    ok = (fl.stability == "stable") & np.isfinite(fl.pitch_amplitude)
    return np.where(ok, np.degrees(fl.pitch_amplitude), np.where(fl.stability == "untrusted", np.nan, np.inf))


def floquet_rate(ev, e: float = ELLIPTIC_E) -> np.ndarray:
    """max ln|rho| / (2 pi), the exact-orbit counterpart of max Re s (per radian of orbit angle), (N,).

    Continuous across the stability boundary (t_half_elliptic = ln 2 / (-2 pi rate)),
    so the optimizers can work on it; 1.0 where no periodic motion was found or the
    search ran out of its budget (an optimizer treats both as far infeasible).

    Parameters
    ----------
    ev : Evaluation
    e : float
        Eccentricity, 0 <= e < 1.
    """
    fl = _floquet_of(ev, e)
    rate = np.max(np.log(np.abs(fl.multipliers)), axis=1) / (2.0 * np.pi)
    return np.where(np.isfinite(rate), rate, 1.0)


def trace_crossings(chart: Chart, level: float = -2.0) -> list[list[float]]:
    """The eccentricities where tr Phi crosses ``level`` along each sigma_p's row (linear interpolation).

    Parameters
    ----------
    chart : Chart
    level : float
        -2 for the period-doubling boundary, +2 for the other.

    Returns
    -------
    list of lists of float
        Per sigma_p, in ascending e.
    """
    out = []
    for tr in chart.trace:
        d = tr - level
        xs = []
        for j in range(len(d) - 1):
            if np.isfinite(d[j]) and np.isfinite(d[j + 1]) and d[j] * d[j + 1] < 0:
                xs.append(float(chart.e[j] - d[j] * (chart.e[j + 1] - chart.e[j]) / (d[j + 1] - d[j])))
        out.append(xs)
    return out
