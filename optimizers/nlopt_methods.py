"""``nlopt:ALGORITHM``: any NLopt algorithm by name, on the problem's continuous forms.

* Coordinates are scaled to [0, 1]^n over the bounds; points are clipped.
* The objective handed to NLopt is the continuous form (e.g. max Re s), never
  t_half; constraints are their continuous ``g <= 0`` forms. Every value is
  finite (a non-finite one, which only a singular resonance could produce,
  is replaced by 1e6).
* Gradients for ``LD_``/``GD_`` algorithms (and AUGLAG/MLSL with a
  derivative-based subsidiary): central finite differences in scaled
  coordinates, step 1e-6 (one-sided at a bound), all 2n points evaluated in
  one batch and recorded in the history (phase ``gradient``).
* Constraints on an algorithm that has none are routed through AUGLAG with
  the algorithm as the subsidiary optimizer. MLSL and AUGLAG get a default
  subsidiary (LN_BOBYQA, or LD_MMA for derivative-based ones), or name it:
  ``nlopt:AUGLAG:LN_SBPLX``.
* RoundoffLimited, ForcedStop, invalid arguments and failures are caught;
  the best feasible point seen is returned.
"""

from __future__ import annotations

import functools

import nlopt
import numpy as np
from ggopt.core.spacecraft.params import suggest

from .base import Algorithm, Capabilities, LocalStop, Method, Run, Stop, register_prefix
from .problem import OptimizeError
from .sensitivity import central_differences

__all__ = ["NLoptAlgorithm", "nlopt_algorithms", "nlopt_capabilities"]

_CONSTRAINED = {"LN_COBYLA", "LD_MMA", "LD_CCSAQ", "LD_SLSQP", "GN_ISRES", "GN_ORIG_DIRECT", "GN_ORIG_DIRECT_L",
                "GN_AGS", "AUGLAG", "AUGLAG_EQ", "LD_AUGLAG", "LD_AUGLAG_EQ", "LN_AUGLAG", "LN_AUGLAG_EQ"}
_STOCHASTIC = {"GN_CRS2_LM", "GN_ISRES", "GN_ESCH", "GN_DIRECT_L_RAND", "GN_DIRECT_L_RAND_NOSCAL", "GN_MLSL",
               "GD_MLSL", "G_MLSL", "GD_STOGO_RAND", "LN_PRAXIS"}
_NEEDS_LOCAL = {"AUGLAG", "AUGLAG_EQ", "LD_AUGLAG", "LD_AUGLAG_EQ", "LN_AUGLAG", "LN_AUGLAG_EQ",
                "G_MLSL", "G_MLSL_LDS", "GN_MLSL", "GN_MLSL_LDS", "GD_MLSL", "GD_MLSL_LDS"}


def nlopt_algorithms() -> list[str]:
    """Every algorithm name of the installed NLopt."""
    return sorted(n for n in dir(nlopt) if n.isupper() and isinstance(getattr(nlopt, n), int)
                  and (n[:3] in ("GN_", "GD_", "LN_", "LD_", "G_M") or n.startswith("AUGLAG")))


def _default_local(name: str, inequalities: bool = False) -> str:
    """The subsidiary of AUGLAG/MLSL when none is named. AUGLAG_EQ passes inequality
    constraints on to its subsidiary, which must then handle them."""
    deriv = name.startswith(("LD_", "GD_"))
    if inequalities and name.endswith("AUGLAG_EQ"):
        return "LD_MMA" if deriv else "LN_COBYLA"
    return "LD_MMA" if deriv else "LN_BOBYQA"


def _handles_inequalities(name: str, local: str | None) -> bool:
    """Whether ``name`` (with its subsidiary) takes inequality constraints itself."""
    if name.endswith("AUGLAG_EQ"):
        sub = local or _default_local(name, True)
        return sub in _CONSTRAINED
    return name in _CONSTRAINED


def nlopt_capabilities(name: str, local: str | None = None) -> Capabilities:
    """Declared capabilities of one NLopt algorithm (with its subsidiary, if any)."""
    sub = local or (_default_local(name) if name in _NEEDS_LOCAL else None)
    grad = name[1] == "D" or (sub is not None and sub[1] == "D")
    return Capabilities(bounds=True, constraints=True, gradient=grad,
                        scope="global" if name.startswith("G") else "local",
                        stochastic=name in _STOCHASTIC or (sub in _STOCHASTIC if sub else False))


class NLoptAlgorithm(Algorithm):
    """An NLopt algorithm by name on the continuous forms (see the module docs).

    Options: ``xtol_rel`` (1e-8), ``ftol_abs`` (1e-12), ``population`` (0:
    NLopt's default), ``initial_step`` (scaled units, 0: NLopt's default),
    ``local`` (subsidiary algorithm for AUGLAG/MLSL), ``local_xtol_rel`` (1e-8).
    An iteration is one objective call (NLopt exposes no iteration count).
    """

    defaults = {"xtol_rel": 1e-8, "ftol_abs": 1e-12, "population": 0, "initial_step": 0.0, "local": None,
                "local_xtol_rel": 1e-8}
    default_budget = (2000, None)

    def __init__(self, algorithm: str, **options):
        names = nlopt_algorithms()
        up = algorithm.strip().upper()
        if ":" in up:  # nlopt:AUGLAG:LN_SBPLX
            up, sub = up.split(":", 1)
            options.setdefault("local", sub)
        if up not in names:
            raise OptimizeError(f"unknown NLopt algorithm '{algorithm}'{suggest(up, names)}; valid: {', '.join(names)}")
        self.algorithm = up
        self.name = f"nlopt:{up}"
        super().__init__(**options)
        local = self.options["local"]
        if local is not None:
            local = str(local).upper()
            if local not in names or local in _NEEDS_LOCAL or local.startswith("G"):
                raise OptimizeError(f"subsidiary algorithm '{local}' is not a local NLopt algorithm; "
                                    "valid: an LN_ or LD_ algorithm, e.g. LN_BOBYQA")
            self.options["local"] = local
        self.capabilities = nlopt_capabilities(up, local)
        if self.capabilities.scope == "global":
            self.default_budget = (5000, None)

    def check(self, problem) -> None:
        super().check(problem)
        if self.algorithm == "GN_AGS" and problem.n > 10:
            raise OptimizeError("nlopt:GN_AGS handles at most 10 free variables")

    # -- the run ---------------------------------------------------------
    def _subsidiary(self, alg: str, n: int):
        """An NLopt object for ``alg`` with its own subsidiary when it needs one."""
        opt = nlopt.opt(getattr(nlopt, alg), n)
        if alg in _NEEDS_LOCAL:
            sub = self.options["local"] or _default_local(alg, self._inequalities)
            lo = nlopt.opt(getattr(nlopt, sub), n)
            lo.set_xtol_rel(float(self.options["local_xtol_rel"]))
            lo.set_ftol_abs(float(self.options["ftol_abs"]))
            opt.set_local_optimizer(lo)
        return opt

    def solve(self, run: Run, u0, b0, phase: str | None = None):
        problem = run.problem
        n, m = problem.n, problem.n_constraints
        phase = phase or self.name
        alg = self.algorithm
        self._inequalities = m > 0
        routed = m > 0 and not _handles_inequalities(alg, self.options["local"])
        opt = self._configured(n, routed, run)
        pending: list = []  # a Stop raised inside a callback, re-raised after NLopt returns
        fobj, fcons = self._callbacks(run, phase, m, pending)
        opt.set_min_objective(fobj)
        for c in fcons:
            opt.add_inequality_constraint(c, 1e-10)
        left = run.remaining()
        if np.isfinite(left):
            opt.set_maxeval(max(1, int(left)))
        if run.max_time is not None:
            opt.set_maxtime(max(1e-3, run.max_time - run.elapsed()))
        note = f" (constraints routed through AUGLAG with {alg})" if routed else ""
        failure = _optimize(opt, u0)
        if pending:
            raise pending[0]
        return _outcome(alg, opt, failure, note)

    def _configured(self, n: int, routed: bool, run: Run):
        """The NLopt object on the unit box, with its tolerances, options and seed (AUGLAG when routed)."""
        if routed:
            opt = nlopt.opt(nlopt.AUGLAG, n)
            sub = self._subsidiary(self.algorithm, n)
            sub.set_xtol_rel(float(self.options["xtol_rel"]))
            sub.set_ftol_abs(float(self.options["ftol_abs"]))
            opt.set_local_optimizer(sub)
        else:
            opt = self._subsidiary(self.algorithm, n)
        opt.set_lower_bounds(np.zeros(n))
        opt.set_upper_bounds(np.ones(n))
        opt.set_xtol_rel(float(self.options["xtol_rel"]))
        opt.set_ftol_abs(float(self.options["ftol_abs"]))
        if self.options["population"]:
            opt.set_population(int(self.options["population"]))
        if self.options["initial_step"]:
            opt.set_initial_step(float(self.options["initial_step"]))
        if run.seed is not None:
            nlopt.srand(int(run.seed) % (2**31))
        return opt

    @staticmethod
    def _callbacks(run: Run, phase: str, m: int, pending: list):
        """NLopt's objective and constraint callbacks, sharing one evaluation (and gradient) per point.

        A budget stop inside a callback is kept in ``pending`` and NLopt is
        stopped with ForcedStop (it must not see ggopt's exceptions).
        """
        cache: dict = {}

        def point(u, need_grad):
            key = u.tobytes()
            hit = cache.get(key)
            if hit is None or (need_grad and hit[1] is None):
                b = hit[0] if hit is not None else run.evaluate(u[None, :], phase=phase)
                jac = None
                if need_grad:
                    jac = central_differences(  # (n, 1+m)
                        run, u, lambda bb: np.column_stack([bb.surrogate, bb.g]) if m else bb.surrogate)
                    run.njev += 1
                cache.clear()
                cache[key] = hit = (b, jac)
            return hit

        def guarded(fn):
            return nlopt_guard(lambda u, grad: fn(np.clip(np.asarray(u, dtype=float), 0.0, 1.0), grad), pending)

        def fobj(u, grad):
            b, jac = point(u, grad.size > 0)
            if grad.size > 0:
                grad[:] = jac[:, 0]
            run.iteration(None)
            if run.max_iter_reached():
                raise Stop(2, f"max_iter {run.max_iter} reached")
            return float(b.surrogate[0])

        def fcon(j):
            def c(u, grad):
                b, jac = point(u, grad.size > 0)
                if grad.size > 0:
                    grad[:] = jac[:, 1 + j]
                return float(b.g[0, j])
            return c

        return guarded(fobj), [guarded(fcon(j)) for j in range(m)]


def nlopt_guard(fn, pending: list):
    """``fn`` as an NLopt callback: a ggopt stop inside it is kept in ``pending`` and NLopt is stopped.

    NLopt must not see ggopt's exceptions (Stop, LocalStop, Ctrl-C); the
    caller re-raises ``pending[0]`` once NLopt has returned. After a stop,
    every further call stops NLopt at once.
    """
    def wrapper(*args):
        if pending:
            raise nlopt.ForcedStop()
        try:
            return fn(*args)
        except (Stop, LocalStop, KeyboardInterrupt) as exc:
            pending.append(exc)
            raise nlopt.ForcedStop() from None
    return wrapper


def _optimize(opt, u0) -> str | None:
    """Run NLopt from ``u0``; its failure in words, or None when it returned normally."""
    try:
        opt.optimize(np.clip(np.asarray(u0, dtype=float), 0.0, 1.0))
    except nlopt.RoundoffLimited:
        return "roundoff limited"
    except nlopt.ForcedStop:
        return "forced stop"
    except (nlopt.invalid_argument, ValueError) as exc:
        return f"invalid argument{': ' + str(exc) if str(exc) else ''}"
    except (nlopt.exception, RuntimeError, SystemError, MemoryError) as exc:
        return f"failure ({type(exc).__name__}{': ' + str(exc) if str(exc) else ''})"
    return None


def _outcome(alg: str, opt, failure: str | None, note: str) -> tuple[int, str]:
    """(status, message) of a finished NLopt run (:data:`ggopt.optimizers.STATUS`)."""
    if failure == "roundoff limited":
        return 0, f"NLopt {alg}: converged as far as rounding allows (roundoff limited){note}"
    if failure is not None:
        return 6, f"NLopt {alg}: {failure}; best point seen{note}"
    code = opt.last_optimize_result()
    text = {nlopt.SUCCESS: "success", nlopt.STOPVAL_REACHED: "stopval reached",
            nlopt.FTOL_REACHED: "ftol reached", nlopt.XTOL_REACHED: "xtol reached",
            nlopt.MAXEVAL_REACHED: "maxeval reached", nlopt.MAXTIME_REACHED: "maxtime reached"}.get(code, str(code))
    if code == nlopt.MAXEVAL_REACHED:
        return 1, f"NLopt {alg}: max_evals reached{note}"
    if code == nlopt.MAXTIME_REACHED:
        return 3, f"NLopt {alg}: max_time reached{note}"
    return 0, f"NLopt {alg}: converged ({text}){note}"


def _resolve(rest: str) -> Method:
    algo = NLoptAlgorithm(rest)  # validates the name
    return Method(algo.name, algo.capabilities, "NLopt " + algo.algorithm, functools.partial(NLoptAlgorithm, rest))


register_prefix("nlopt", _resolve)
