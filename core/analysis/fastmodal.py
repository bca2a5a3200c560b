"""Generated modal code: design keys to every block's first-order state matrix, for a batch or one design.

The linear equations of a description are generated once as a traced
program (:class:`~ggopt.core.spacecraft.linear.LinearModel`, docs/spacecraft.md). This
module carries that trace on through the modal analysis of
:mod:`ggopt.core.analysis.modal` (docs/model.md section 6): the symmetry blocks
``T^T X T``, the inverse of each block's inertia matrix (the adjugate, as
:func:`ggopt.core.analysis.modal._inverse`) and the lower half of the state matrix

    S = [[0, I], [-M^-1 K, -M^-1 D]],

and, for a one-coordinate block, the coefficients of its quadratic. The
result, :class:`ModalProgram`, is one straight-line program of
``+ - * / sqrt`` per (description, group). Run on (N,) arrays it evaluates a
batch; run on Python floats it evaluates one design without numpy's per-call
overhead (the small-batch path of the optimizers). Both perform the same
IEEE operations in the same order, so they give the same state matrices to
the last bit, and LAPACK's ``dgeev`` (numpy's ``eigvals``) is then called on
each matrix alone: the eigenvalues of a design do not depend on the batch it
is in, nor on the size of that batch (tests/test_fastmodal.py). No BLAS call
remains before the eigen solver, so the matrices do not depend on the
OpenBLAS kernel either.

:class:`DesignSpace` is what a :class:`~ggopt.optimizers.Problem`, a sweep or a
library call with the same keys evaluates many times: a description, a
group, a base design (validated once) and the free keys. Per call it checks
only the free values' ranges (vectorized; a failing batch is handed to the
full validation for its error message) and skips the broadcasting and
validation of :func:`ggopt.core.analysis.evaluate.evaluate`.
"""

from __future__ import annotations

import cmath
import itertools
import math
import operator
from functools import cached_property
from typing import Mapping, Sequence

import numpy as np
from numpy.linalg import _umath_linalg

from .evaluate import Evaluation, raise_if_inaccurate, t_half_of_roots
from .forced import ForcedResponse, forced_response
from .modal import SPREAD_SCREEN, BlockModes, GroupModes, _quadratic_roots

__all__ = ["ModalProgram", "modal_program", "DesignSpace", "SMALL_BATCH", "eigvals"]

#: Batches up to this size (a sensitivity stencil of 1 + 2n designs among them) run the program on Python
#: floats, one design at a time (measured: 99 us against 196 us on arrays for 8 three-axis designs, even at 16).
SMALL_BATCH = 12

#: Designs whose outputs a DesignSpace keeps for its next small batches (the same design, the same outputs).
RECENT = 64

#: Designs of one-design evaluations (:meth:`DesignSpace.evaluate` of one row) whose outputs and roots a
#: DesignSpace keeps, the oldest dropped first. A Pareto level's final task polishes again from the end of
#: its first restart and evaluates the designs that restart did, about 2,900 evaluations later (1,661 of
#: a three-axis level's 4,899 one-design evaluations, measured).
RECENT_ONES = 4096

#: Set False to evaluate every batch through the general path (the benchmarks' baseline).
ENABLED = True


def eigvals(S: np.ndarray) -> np.ndarray:
    """Eigenvalues (N, m) complex of a stack of real (N, m, m) matrices: numpy's own LAPACK call.

    The gufunc behind :func:`numpy.linalg.eigvals` (``dgeev``, one matrix at a
    time), without its wrapper's checks: a design whose solver fails comes back
    as nan (the caller checks), and the result is complex even when every root is real.
    """
    return _umath_linalg.eigvals(S, signature="d->D")


class _Unavailable(Exception):
    pass


class ModalProgram:
    """The generated modal code of one description and group (module docstring).

    Attributes
    ----------
    systems : list of dict
        Per system of the group: its name, coordinate indices, blocks and
        output slices.
    n_out : int
        The program's outputs.
    """

    def __init__(self, spacecraft, group: str):
        from ..spacecraft.linear import _HUB, _blocks, linear_model

        lm = linear_model(spacecraft)
        if not lm.structurally_decoupled:
            raise _Unavailable("pitch and roll-yaw couple: the full linearization")
        self.lm = lm
        e = lm.entries
        tape = lm._tape
        want = {"longitudinal": ("longitudinal",), "lateral": ("lateral",),
                "three-axis": ("longitudinal", "lateral")}[group]
        symmap = lm.symmetry_candidate()
        outs: list = []
        self.systems = []
        for name in want:
            idx = lm.pitch if name == "longitudinal" else lm.other
            equilibrium, split = lm.identities(idx)
            if not equilibrium:
                raise _Unavailable("q = 0 is not an identity equilibrium: trims per design")
            coords = tuple(lm.coordinates[i] for i in idx)
            bkey = (tuple(idx), coords)
            if bkey not in lm._blocks_cache:
                lm._blocks_cache[bkey] = _blocks(symmap, tuple(idx), coords, _HUB)
            blocks = lm._blocks_cache[bkey] if split else ()
            if lm._blocks_cache[bkey] and not split:
                raise _Unavailable("the mirror split is checked per batch")
            m = len(idx)
            M = [[e["M"][i][j] for j in idx] for i in idx]
            DG = [[e["G"][i][j] for j in idx] for i in idx]
            for a, i in enumerate(idx):
                DG[a][a] = DG[a][a] + e["c"][i]
            K = [[e["K"][i][j] for j in idx] for i in idx]
            unforced = lm.unforced(idx)
            sysinfo = {"name": name, "idx": tuple(idx), "m": m, "blocks": [], "unforced": unforced}
            sysinfo["mats"] = len(outs)
            outs += [X[a][b] for X in (M, DG, K) for a in range(m) for b in range(m)]
            if not unforced:
                sysinfo["forcing"] = len(outs)
                outs += [e["fy"][i] for i in idx] + [e["Qg"][i] for i in idx]
            pieces = [(b.symmetry, b.T) for b in blocks] or [("full", np.eye(m))]
            for symmetry, T in pieces:
                nb = T.shape[1]
                Mb, Db, Kb = (_project(X, T) for X in (M, DG, K))
                info = {"symmetry": symmetry, "nb": nb, "at": len(outs), "top": _top_list(nb),
                        "shape": (1, 2 * nb, 2 * nb), "blank": np.concatenate([_top(nb).ravel(), np.zeros(2 * nb * nb)])}
                if nb == 1:
                    outs += [Mb[0][0], Db[0][0], Kb[0][0]]
                elif nb <= 3:
                    Minv = _inverse(Mb)
                    KD = [Kb[r] + Db[r] for r in range(nb)]  # [K D], nb x 2nb
                    for r in range(nb):
                        for c in range(2 * nb):
                            acc = Minv[r][0] * KD[0][c]
                            for k in range(1, nb):
                                acc = acc + Minv[r][k] * KD[k][c]
                            outs.append(-acc)
                else:
                    raise _Unavailable(f"a block of {nb} coordinates")
                sysinfo["blocks"].append(info)
            self.systems.append(sysinfo)
        self.n_out = len(outs)
        self._blocks_one = [b for info in self.systems for b in info["blocks"]]  # in the order of the roots
        self._block_groups = [info["name"] for info in self.systems for b in info["blocks"]]
        self.keys = tuple(spacecraft.keys)
        batch = tape.compile(outs, broadcast=False)
        self._run_arrays = batch
        namespace = {"sqrt": math.sqrt, "full": np.full}
        # on Python floats the arrays' ``del`` lines only cost time: the same operations without them
        floats = "\n".join(line for line in batch.source.splitlines() if not line.lstrip().startswith("del "))
        exec(compile(floats, "<ggopt generated modal code>", "exec"), namespace)  # noqa: S102
        self._run_floats = namespace["run"]
        self.n_ops = batch.n_ops
        self._powers = "**" in batch.source  # a float power can be complex where numpy's is nan

    def outputs(self, params: Mapping[str, np.ndarray], n: int) -> np.ndarray:
        """The program's outputs for N designs, (n_out, N): (N,) arrays through numpy."""
        out = self._run_arrays(params, n)
        dtype = np.result_type(float, *(v for v in out if isinstance(v, np.ndarray)))
        buf = np.empty((self.n_out, n), dtype)
        for i, v in enumerate(out):
            buf[i] = v
        return buf

    def row_program(self, inputs: Mapping[str, tuple]):
        """The program on Python floats specialized to a design space: ``run(row) -> outputs``.

        ``inputs`` maps each design key to ``("row", j)`` (the free value ``row[j]``) or ``("c", value)``
        (a fixed value). Every operation whose operands are all fixed is done here, once, on the same
        Python floats as :meth:`outputs_one` would do it per call (the same IEEE operations in the same
        order: the same bits); the rest are generated as code. An operation that would raise or turn
        complex on its fixed operands is left in the code, so that it does so per call, as before.
        Cached per ``inputs`` (designs of one space, the Pareto levels' problems of one base)."""
        key = tuple(sorted(inputs.items()))
        cache = self.__dict__.setdefault("_row_programs", {})
        run = cache.get(key)
        if run is None:
            if len(cache) >= 64:
                cache.clear()
            run = cache[key] = _row_program(self._run_arrays.ops, self._run_arrays.outs, inputs)
        return run

    def outputs_one(self, values: Mapping[str, float]) -> list | None:
        """The outputs of one design from Python floats; None where numpy's semantics would differ."""
        try:
            out = self._run_floats(values, 1)
        except (ZeroDivisionError, OverflowError, ValueError):
            return None
        if self._powers and any(type(v) is complex for v in out):
            return None
        return out

    def state_matrices(self, buf: np.ndarray) -> list:
        """Every block's first-order state matrix, ``[(group, symmetry, S (N, 2nb, 2nb))]``, from outputs
        ``buf`` (n_out, N) (a one-coordinate block's is [[0, 1], [-k/m, -d/m]])."""
        N = buf.shape[1]
        out = []
        for info in self.systems:
            for b in info["blocks"]:
                nb, a = b["nb"], b["at"]
                S = np.empty((N, 2 * nb, 2 * nb))
                S[:, :nb] = _top(nb)
                if nb == 1:
                    S[:, 1, 0] = -(buf[a + 2] / buf[a])
                    S[:, 1, 1] = -(buf[a + 1] / buf[a])
                else:
                    S[:, nb:, :] = buf[a:a + 2 * nb * nb].T.reshape(N, nb, 2 * nb)
                out.append((info["name"], b["symmetry"], S))
        return out

    def solve_one(self, out: list):
        """(systems, modes, roots) of one design from :meth:`outputs_one` (Python floats), with as few
        numpy calls as it takes: the same numbers as :meth:`solve` of the same outputs. ``roots`` is
        every root as Python complex numbers, in the order of ``Evaluation.eigenvalues()``."""
        blocks, roots, _ = self.roots_one(out)
        return self.systems_one(out), self.modes_one(blocks), roots

    def roots_one(self, out: list):
        """(per block (1, 2nb) complex roots, every root as Python complex numbers, screened) of one
        design's outputs; ``screened`` is True where some block's roots spread enough to need
        :func:`ggopt.core.analysis.modal.accuracy_check` (:func:`ggopt.core.analysis.modal._screen`)."""
        if not math.isfinite(sum(out)):
            raise FloatingPointError("non-finite matrices")
        blocks, roots, screened = [], [], False
        for b in self._blocks_one:
            nb, a = b["nb"], b["at"]
            if nb == 1:
                try:
                    r = list(_quadratic_roots_one(out[a], out[a + 1], out[a + 2]))
                except (ZeroDivisionError, OverflowError, ValueError):
                    raise FloatingPointError("no roots in floats") from None
                s = None
            else:  # [0, I] on top, the program's rows below: the same matrix as state_matrices' (a copy)
                m2 = 2 * nb * nb
                S = b["blank"].copy()
                S[m2:] = out[a:a + m2]
                s = eigvals(S.reshape(b["shape"]))
                r = s[0].tolist()
                if not screened:  # _screen's test of one design, on these Python numbers
                    lo = hi = abs(r[0])
                    for z in r:  # min() and max() of the magnitudes: the same comparisons, one pass
                        m = abs(z)
                        if m < lo:
                            lo = m
                        if m > hi:
                            hi = m
                    screened = not (lo > 0 and hi <= SPREAD_SCREEN * lo)
            if not cmath.isfinite(sum(r)):
                raise FloatingPointError("non-finite roots")
            roots += r
            blocks.append((s, r))
        return blocks, roots, screened

    def modes_one(self, blocks: list) -> tuple:
        """The GroupModes of one design from :meth:`roots_one`'s blocks."""
        modes, i = [], 0
        for info in self.systems:
            bm = []
            for b in info["blocks"]:
                s, r = blocks[i]
                i += 1
                bm.append(BlockModes(info["name"], b["symmetry"], np.array([r]) if s is None else s, None))
            modes.append(GroupModes(info["name"], tuple(self.lm.coordinates[j] for j in info["idx"]), tuple(bm)))
        return tuple(modes)

    def systems_one(self, out: list) -> tuple:
        """The SecondOrderSystems (N = 1) of one design's outputs."""
        return tuple(self.system_one(out, i) for i in range(len(self.systems)))

    def system_one(self, out: list, i: int):
        """The SecondOrderSystem (N = 1) of system ``i`` (of :attr:`systems`) of one design's outputs."""
        from ..spacecraft.linear import _system

        lm = self.lm
        info = self.systems[i]
        m = info["m"]
        mm = m * m
        at = info["mats"]
        mats = np.array(out[at:at + 3 * mm]).reshape(3, 1, m, m)
        F = None
        if not info["unforced"]:
            f = info["forcing"]
            F = 2.0 * np.array([out[f:f + m]]) - 1j * np.array([out[f + m:f + 2 * m]])
        return _system(lm, lm.symmetry_candidate(), info["name"], info["idx"], mats[0], mats[1], mats[2], F,
                       verified=True)

    def forced_one(self, out: list, i: int):
        """:func:`~ggopt.core.analysis.forced.forced_response` of system ``i`` (a forced one) of one design's
        outputs, without building its SecondOrderSystem: the same bits.

        ``Z = K - M + iD`` and ``F = 2 fy - i Qg`` from the outputs as numpy computes them from
        :meth:`system_one`'s arrays (a float array and ``1j *`` a float array are complex numbers whose
        parts are these sums and products, each product exact), in Python floats; then the same LAPACK
        solve (zgesv, its gufunc called directly) and the same amplitude and phase operations. None where
        that path might not give a finite answer the same way (a forcing near zero to rounding, which
        :func:`~ggopt.core.spacecraft.linear._system` drops; a singular ``Z``, which
        :func:`forced_response` solves design by design): the caller takes :func:`forced_response`."""
        info = self.systems[i]
        m, at, f = info["m"], info["mats"], info["forcing"]
        mm = m * m
        rows, k = [], at
        for r in range(m):
            row = []
            for c in range(m):
                M, D, K = out[k], out[k + mm], out[k + 2 * mm]
                row.append(complex((K - M) + (0.0 * D - 0.0), 0.0 + (0.0 + D)))
                k += 1
            rows.append(row)
        F = [complex(2.0 * out[f + j] - (0.0 * out[f + m + j] - 0.0), 0.0 - (0.0 + out[f + m + j])) for j in range(m)]
        # _system keeps F where some |F_j| > 1e-12 |trace M| (einsum's trace, rounded): surely so here
        if not max(abs(z) for z in F) > 1.0000001e-12 * sum(abs(out[at + j * (m + 1)]) for j in range(m)):
            return None
        with np.errstate(all="ignore"):
            Q = _umath_linalg.solve(np.array([rows]), np.array([[[z] for z in F]]), signature="DD->D")[..., 0]
        if not cmath.isfinite(np.add.reduce(Q, axis=None)):
            return None
        amp = np.abs(Q)
        phase = np.where(np.isfinite(amp), np.degrees(np.angle(Q)), np.nan)
        coords = info.get("coords")
        if coords is None:
            coords = info["coords"] = tuple(self.lm.coordinates[j] for j in info["idx"])
        return ForcedResponse(coords, amp, phase)

    def solve(self, buf: np.ndarray, small: bool = False):
        """(systems, modes) of the designs whose outputs are ``buf`` (n_out, N); raises FloatingPointError
        where a matrix or root is not finite (the caller re-evaluates through the general path)."""
        from ..spacecraft.linear import _system

        N = buf.shape[1]
        if not np.isfinite(buf).all():
            raise FloatingPointError("non-finite matrices")
        lm = self.lm
        symmap = lm.symmetry_candidate()
        syss, modes = [], []
        for info in self.systems:
            m = info["m"]
            mm = m * m
            at = info["mats"]
            M, DG, K = (buf[at + a * mm:at + (a + 1) * mm].T.reshape(N, m, m) for a in range(3))
            F = None
            if not info["unforced"]:
                f = info["forcing"]
                F = 2.0 * buf[f:f + m].T - 1j * buf[f + m:f + 2 * m].T
            sys = _system(lm, symmap, info["name"], info["idx"], M, DG, K, F, verified=True)
            blocks = []
            for b in info["blocks"]:
                nb, a = b["nb"], b["at"]
                if nb == 1 and small:
                    try:
                        s = np.array([_quadratic_roots_one(*buf[a:a + 3, 0].tolist())])
                    except (ZeroDivisionError, OverflowError, ValueError):
                        raise FloatingPointError("no roots in floats") from None
                elif nb == 1:
                    s = _quadratic_roots(buf[a], buf[a + 1], buf[a + 2])
                else:
                    S = np.empty((N, 2 * nb, 2 * nb))
                    S[:, :nb] = _top(nb)
                    S[:, nb:, :] = buf[a:a + 2 * nb * nb].T.reshape(N, nb, 2 * nb)
                    s = eigvals(S)
                if not np.isfinite(s).all():
                    raise FloatingPointError("non-finite roots")
                blocks.append(BlockModes(info["name"], b["symmetry"], s, None))
            syss.append(sys)
            modes.append(GroupModes(info["name"], sys.coords, tuple(blocks)))
        return tuple(syss), tuple(modes)


_TOPS: dict = {}


def _top(nb: int) -> np.ndarray:
    """The upper half [0, I] of a state matrix of nb coordinates."""
    if nb not in _TOPS:
        _TOPS[nb] = np.hstack([np.zeros((nb, nb)), np.eye(nb)])
    return _TOPS[nb]


_TOP_LISTS: dict = {}


def _top_list(nb: int) -> list:
    """The upper half [0, I] of a state matrix of nb coordinates, row-major, as a list of floats."""
    if nb not in _TOP_LISTS:
        _TOP_LISTS[nb] = _top(nb).ravel().tolist()
    return _TOP_LISTS[nb]


def _quadratic_roots_one(m: float, d: float, k: float) -> tuple:
    """:func:`ggopt.core.analysis.modal._quadratic_roots` of one design in Python floats: the same operations."""
    disc = d * d - 4.0 * m * k
    osc = disc < 0
    re = -d / (2.0 * m)
    im = math.sqrt(-disc if osc else 0.0) / (2.0 * m)
    root = math.sqrt(0.0 if osc else disc)
    q = -0.5 * (d + (root if d >= 0 else -root))
    r1 = 0.0 if q == 0 else q / m
    r2 = 0.0 if q == 0 else k / q
    if osc:
        return (re + 1j * im, re - 1j * im)
    return (complex(r1), complex(r2))


_FOLD = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": operator.truediv, "**": operator.pow}


def _row_program(ops: list, outs: list, inputs: Mapping[str, tuple]):
    """:meth:`ModalProgram.row_program`: generated code ``run(row)`` of the operations ``ops`` (a traced
    program, :meth:`ggopt.core.spacecraft.tape.Tape.compile`) that depend on a free value, the others done
    here on Python floats (an operation that raises or turns complex stays in the code)."""
    known: dict = {}  # register -> its value, where every operand is fixed
    consts: dict = {}  # names of the values a literal would not spell (inf, nan, -0.0)

    def lit(v: float) -> str:
        if math.isfinite(v) and v != 0.0:
            return repr(v) if v > 0.0 else f"({v!r})"
        if v == 0.0 and math.copysign(1.0, v) > 0.0:
            return "0.0"
        name = f"k{len(consts)}"
        consts[name] = v
        return name

    def operand(x):  # (value or None, its source text or None)
        if x[0] == "c":
            return float(x[1]), None
        if x[1] in known:
            return known[x[1]], None
        return None, f"r{x[1]}"

    lines = ["def run(row):"]
    for i, (op, a, b) in ops:
        if op == "in":
            src = inputs[a]
            if src[0] == "row":
                lines.append(f"    r{i} = row[{src[1]}]")
            else:
                known[i] = float(src[1])
            continue
        (va, ta), (vb, tb) = operand(a), (operand(b) if b is not None else (None, None))
        if ta is None and tb is None:  # fixed operands: the operation done once, here
            try:
                v = math.sqrt(va) if op == "sqrt" else _FOLD[op](va, vb)
            except (ZeroDivisionError, OverflowError, ValueError):
                v = None
            if type(v) is float:
                known[i] = v
                continue
        ta = lit(va) if ta is None else ta
        if op == "sqrt":
            lines.append(f"    r{i} = sqrt({ta})")
        else:
            lines.append(f"    r{i} = {ta} {op} {lit(vb) if tb is None else tb}")
    items = []
    for o in outs:
        v, t = operand(o)
        items.append(lit(v) if t is None else t)
    lines.append(f"    return [{', '.join(items)}]")
    namespace = {"sqrt": math.sqrt, **consts}
    exec(compile("\n".join(lines), "<ggopt generated modal code, one design space>", "exec"), namespace)  # noqa: S102
    run = namespace["run"]
    run.n_ops = sum(1 for line in lines[1:-1] if "row[" not in line)
    return run


def _project(X, T) -> list:
    """T^T X T of a traced m x m matrix, summed in a fixed order (the entries of T are constants)."""
    m, nb = T.shape
    out = [[0.0] * nb for _ in range(nb)]
    for a in range(nb):
        for b in range(nb):
            acc = 0.0
            for i in range(m):
                if T[i, a] == 0.0:
                    continue
                for j in range(m):
                    if T[j, b] == 0.0:
                        continue
                    acc = acc + (float(T[i, a]) * float(T[j, b])) * X[i][j]
            out[a][b] = acc
    return out


def _inverse(M) -> list:
    """The inverse of a traced 2x2 or 3x3 matrix by its adjugate, as :func:`ggopt.core.analysis.modal._inverse`."""
    n = len(M)
    if n == 2:
        a, b, c, d = M[0][0], M[0][1], M[1][0], M[1][1]
        det = a * d - b * c
        return [[d / det, -b / det], [-c / det, a / det]]
    cof = [[M[(i + 1) % 3][(j + 1) % 3] * M[(i + 2) % 3][(j + 2) % 3]
            - M[(i + 1) % 3][(j + 2) % 3] * M[(i + 2) % 3][(j + 1) % 3] for j in range(3)] for i in range(3)]
    det = M[0][0] * cof[0][0] + M[0][1] * cof[0][1] + M[0][2] * cof[0][2]
    return [[cof[j][i] / det for j in range(3)] for i in range(3)]


def modal_program(spacecraft, group: str) -> ModalProgram | None:
    """The :class:`ModalProgram` of a description and group (cached per description), or None where the
    general path is needed (pitch coupled with roll-yaw, a trim, a split checked per batch, a block of
    more than 3 coordinates)."""
    from ..spacecraft.description import derived

    table = derived(spacecraft, "modal", lambda sc: {})
    if group not in table:
        try:
            table[group] = ModalProgram(spacecraft, group)
        except _Unavailable:
            table[group] = None
    return table[group]


class DesignSpace:
    """Designs of one description and group that differ only in some keys: validated once, evaluated fast.

    Parameters
    ----------
    spacecraft : Spacecraft
        The description (the paper's: configs/presets/*.toml).
    group : str
    base : mapping of str to float
        Every design key of the description (validated here, once).
    free : sequence of str
        The keys that vary: the columns of :meth:`evaluate`'s array.
    ties : mapping of str to str, optional
        follower -> leader: the follower takes the leader's value.
    coupled : sequence of str
        Keys whose validity depends on other keys (besides a solid part's
        principal moments, each at most the sum of the other two, always):
        when one of them varies, every call goes through the full validation.
    """

    def __init__(self, spacecraft, group: str, base: Mapping[str, float], free: Sequence[str],
                 ties: Mapping[str, str] | None = None, coupled: Sequence[str] = ()):
        from ..spacecraft.linear import design_batch, inertia_keys

        self._args = (spacecraft, group, dict(base), tuple(free), dict(ties or {}), tuple(coupled))
        self.spacecraft, self.group = spacecraft, group
        # a body's principal moments obey the triangle inequality: the full validation checks them
        coupled = tuple(coupled) + tuple(k for body in inertia_keys(spacecraft) for k in body)
        self.free = tuple(free)
        self.ties = dict(ties or {})
        params, _ = design_batch(spacecraft, {k: float(v) for k, v in base.items()})  # raises DesignError
        self.base = {k: float(v[0]) for k, v in params.items()}
        self.keys = tuple(spacecraft.keys)
        self.program = modal_program(spacecraft, group)
        moving = list(self.free) + [a for a, b in self.ties.items() if b in self.free]
        self._ranges(spacecraft.parameters)
        self._rows = [self.keys.index(k) for k in self.free]
        self._ties = [(self.keys.index(a), self.keys.index(b)) for a, b in self.ties.items()]
        self._base_col = np.array([self.base[k] for k in self.keys], dtype=float)
        # keys whose validity involves other keys are checked by the full validation every call
        self._coupled = any(k in coupled for k in moving)
        # the outputs of the last small batches' designs by their free values: the stencils of a point's
        # eigenvalue and constraint gradients share about 40 % of their designs (x + h w and from_unit(u + h)
        # round alike), measured on a three-axis level solve
        self._recent: dict = {}
        self._ones: dict = {}  # the row's bits -> (outputs, blocks' roots, screened, [forced]) (RECENT_ONES)

    def _ranges(self, p) -> None:
        """The free keys' valid ranges (arrays and lists), for the per-call range check."""
        self._lo, self._hi, self._open = (np.array([p[k].lo for k in self.free], dtype=float),
                                          np.array([p[k].hi for k in self.free], dtype=float),
                                          np.array([bool(p[k].lo_open) for k in self.free]))
        self._lo_list, self._hi_list, self._open_list = self._lo.tolist(), self._hi.tolist(), self._open.tolist()

    def __reduce__(self):  # the generated code is not picklable: rebuilt where it is unpickled
        return (DesignSpace, self._args)

    def _row_in_range(self, row) -> bool:
        return all((lo < v if op else lo <= v) and v <= hi and math.isfinite(v)
                   for v, lo, hi, op in zip(row, self._lo_list, self._hi_list, self._open_list))

    def _in_range(self, X: np.ndarray) -> bool:
        if X.shape[0] == 1:
            return self._row_in_range(X[0].tolist())
        with np.errstate(invalid="ignore"):
            ok = np.isfinite(X) & (X <= self._hi) & np.where(self._open, X > self._lo, X >= self._lo)
        return bool(ok.all())

    def params(self, X: np.ndarray) -> dict:
        """Every design key as (N,) arrays for free values X (N, n), ties applied."""
        P = np.repeat(self._base_col[:, None], X.shape[0], axis=1)
        P[self._rows] = X.T
        for a, b in self._ties:
            P[a] = P[b]
        return dict(zip(self.keys, P))

    def _outputs_row(self, row: list) -> list | None:
        """:meth:`ModalProgram.outputs_one` of the design of free values ``row`` (Python floats), through the
        program specialized to this space (:meth:`ModalProgram.row_program`: the operations on fixed
        values done once): the same outputs, the same None."""
        if len(row) != len(self.free):  # as _values does it (zip), through the general program
            return self.program.outputs_one(self._values(row))
        run = self.__dict__.get("_row_run")
        if run is None:
            inputs = {k: ("c", v) for k, v in self.base.items()}
            for j, k in enumerate(self.free):
                inputs[k] = ("row", j)
            for a, b in self.ties.items():
                inputs[a] = inputs[b]
            run = self._row_run = self.program.row_program(inputs)
        try:
            out = run(row)
        except (ZeroDivisionError, OverflowError, ValueError):
            return None
        if self.program._powers and any(type(v) is complex for v in out):
            return None
        return out

    def _values(self, row) -> dict:
        """Every design key of one design as Python floats, for its free values ``row`` (ties applied)."""
        values = dict(self.base)
        for k, v in zip(self.free, row):
            values[k] = v
        for a, b in self.ties.items():
            values[a] = values[b]
        return values

    def _outputs_small(self, X: np.ndarray) -> np.ndarray | None:
        """The program's outputs (n_out, N) of a small batch, design by design on Python floats (the same
        bits as the arrays'), or None where the floats' semantics differ (the caller takes the arrays)."""
        rows, recent = [], self._recent
        raw, width = np.ascontiguousarray(X, dtype=float).tobytes(), 8 * X.shape[1]
        for i, row in enumerate(X.tolist()):
            key = raw[i * width:(i + 1) * width]  # the bits: 0.0 and -0.0 apart
            out = recent.get(key)
            if out is None:
                out = self._outputs_row(row)
                if out is None:
                    return None
                if len(recent) >= RECENT:
                    recent.clear()
                recent[key] = out
            rows.append(out)
        n_out = self.program.n_out
        return np.fromiter(itertools.chain.from_iterable(rows), float, len(rows) * n_out).reshape(-1, n_out).T

    def _evaluate_one(self, row: list, scalar: bool, key: bytes | None = None):
        """One design on Python floats (:meth:`ModalProgram.roots_one`), or None to take the array path.

        ``key`` (the row's bits): the outputs, roots and forced response of the last RECENT_ONES designs
        so given are kept, as numbers (tuples of floats and arrays, which the garbage collector does not
        traverse; keeping the Evaluations themselves made its passes cost more than the evaluations saved)."""
        values = self._values(row)
        kept = None if key is None else self._ones.get(key)
        forced = None
        if kept is not None:
            out_t, kept_blocks, screened, forced = kept
            out, blocks, roots = list(out_t), [], []
            for s, r in kept_blocks:
                if s is None:
                    r = list(r)
                else:
                    s = s.copy()
                    r = s[0].tolist()
                roots += r
                blocks.append((s, r))
        else:
            out = self._outputs_row(row)
            if out is None:
                return None
            try:
                blocks, roots, screened = self.program.roots_one(out)
            except FloatingPointError:
                return None
            if key is not None:
                ones = self._ones
                if len(ones) >= RECENT_ONES:
                    del ones[next(iter(ones))]
                forced = [None]  # its forced response, once computed (_OneEvaluation.forced)
                ones[key] = (tuple(out), tuple((s.copy(), None) if s is not None else (None, tuple(r)) for s, r in blocks),
                             screened, forced)
        ev = _OneEvaluation(self, values, out, blocks, roots, scalar)
        ev._kept_forced = forced
        if screened:  # roots of very different sizes: the accuracy check, which needs the matrices
            raise_if_inaccurate(self.group, ev.params, ev.systems, ev.groups, 1, 0, self.spacecraft)
        return ev

    def evaluate_one(self, row: Sequence[float], *, scalar: bool = True):
        """The evaluation of one design given as its free values (Python floats, in :attr:`free`'s order):
        :meth:`evaluate` of ``[row]`` without building an array first (a library call in a loop)."""
        if (self.program is not None and ENABLED and not self._coupled and len(row) == len(self.free)
                and self._row_in_range(row)):
            ev = self._evaluate_one(row, scalar)
            if ev is not None:
                return ev
        return self.evaluate(np.array([row], dtype=float), scalar=scalar)

    def state_matrices(self, X: np.ndarray) -> list | None:
        """:meth:`ModalProgram.state_matrices` of free values X (N, n), or None where the program does
        not apply (the caller takes the general path, which also names a bad design)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        prog = self.program
        if prog is None or not ENABLED or self._coupled or not self._in_range(X):
            return None
        buf = self._outputs_small(X) if X.shape[0] <= SMALL_BATCH else None
        if buf is None:
            with np.errstate(all="ignore"):
                buf = prog.outputs(self.params(X), X.shape[0])
        if not np.isfinite(buf).all():
            return None
        return prog.state_matrices(buf)

    def state_matrices_of(self, ev, row: list) -> list | None:
        """:meth:`state_matrices` of ``[row]`` (free values, Python floats) from ``ev``, when ``ev`` is this
        space's one-design evaluation of ``row`` (:meth:`evaluate` of one row): the outputs it computed,
        the same numbers without running the program again. None for any other evaluation."""
        if type(ev) is not _OneEvaluation or ev._space is not self or [ev._values[k] for k in self.free] != row:
            return None
        return self.program.state_matrices(np.array(ev._outputs, dtype=float)[:, None])

    def evaluate(self, X: np.ndarray, *, scalar: bool = False):
        """The :class:`~ggopt.core.analysis.evaluate.Evaluation` of free values X (N, n).

        The same numbers as :func:`ggopt.core.analysis.evaluate.evaluate` of the full designs, to the last bit.
        """
        from .evaluate import evaluate

        X = np.asarray(X, dtype=float)
        if X.ndim == 1:
            X = X[None, :]
        prog = self.program
        if prog is None or not ENABLED or self._coupled or not self._in_range(X):
            return evaluate(self.group, self.params(X), spacecraft=self.spacecraft, scalar=scalar)
        N = X.shape[0]
        if N == 1:  # an optimizer's step: a design evaluated before takes its outputs and roots kept
            ev = self._evaluate_one(X[0].tolist(), scalar, X.tobytes())
            if ev is not None:
                return ev
        params = self.params(X)
        buf = self._outputs_small(X) if N <= SMALL_BATCH else None
        try:
            with np.errstate(all="ignore"):
                if buf is None:
                    buf = prog.outputs(params, N)
                syss, modes = prog.solve(buf, small=N == 1)
        except FloatingPointError:
            return evaluate(self.group, params, spacecraft=self.spacecraft, scalar=scalar)
        raise_if_inaccurate(self.group, params, syss, modes, N, 0, self.spacecraft)
        return Evaluation(self.group, params, syss, modes, scalar=scalar, spacecraft=self.spacecraft)


def one_params(keys: tuple, values: Mapping[str, float]) -> dict:
    """One design's :attr:`Evaluation.params`: each key's (1,) array (the rows of one array), from its values."""
    return dict(zip(keys, np.array([[values[k]] for k in keys])))


class _OneEvaluation(Evaluation):
    """The :class:`~ggopt.core.analysis.evaluate.Evaluation` of one design computed on Python floats.

    Its roots are computed (the same numbers as the batch's, :meth:`ModalProgram.roots_one`); its
    ``params``, ``systems`` and ``groups`` arrays are built the first time they are asked for, so an
    optimizer's step or a library call in a loop that wants only t_half builds none of them.
    """

    def __init__(self, space: DesignSpace, values: dict, out: list, blocks: list, roots: list, scalar: bool):
        self.group = space.group
        self.spacecraft = space.spacecraft
        self.n = 1
        self.scalar = scalar
        self._space, self._values, self._outputs, self._block_roots = space, values, out, blocks
        self._derived = {("one", None, None): roots}
        self._root_list, self._t_half = roots, None

    def t_half(self, group: str | None = None, symmetry: str | None = None):
        """:meth:`Evaluation.t_half` (the same number, :func:`~ggopt.core.analysis.evaluate.t_half_of_roots`),
        of every mode without a cache lookup."""
        if group is not None or symmetry is not None:
            return super().t_half(group, symmetry)
        value = self._t_half
        if value is None:
            value = self._t_half = t_half_of_roots(self._root_list)
        return value if self.scalar else np.array([value])

    @cached_property
    def params(self) -> dict:
        return one_params(*self.params_source)

    @property
    def params_source(self) -> tuple:
        """``(keys, values)``: every design key and its value (Python floats), from which :attr:`params` is
        built (:func:`one_params`); what a consumer keeps to build it later, without this evaluation."""
        return self._space.keys, self._values

    @cached_property
    def systems(self) -> tuple:
        return self._space.program.systems_one(self._outputs)

    @cached_property
    def groups(self) -> tuple:
        return self._space.program.modes_one(self._block_roots)

    # what an optimizer's step asks of one design, without building the arrays above: the same numbers
    @property
    def pitch_group(self) -> str | None:
        """:attr:`Evaluation.pitch_group` from the program's systems (the groups' names, in their order)."""
        return "longitudinal" if "longitudinal" in self._space.program._block_groups else None

    def _one(self, group, symmetry) -> list:
        """The roots of the selected blocks as Python complex numbers: the roots already computed, in the
        order of :meth:`Evaluation._eigenvalues` (the blocks of ``group``, as ``_blocks`` selects them)."""
        key = ("one", group, symmetry)
        roots = self._derived.get(key)
        if roots is None and symmetry is None:
            roots = []
            for (_, r), name in zip(self._block_roots, self._space.program._block_groups):
                if name == group:
                    roots += r
            if roots:
                self._derived[key] = roots
        return roots if roots else super()._one(group, symmetry)

    def forced_pitch(self):
        """:meth:`Evaluation.forced_pitch` on Python numbers: the amplitude where pitch is stable, else inf."""
        value = float(self.forced.amplitude[0, 0]) if self._stable(self.pitch_group, None)[0] else math.inf
        return value if self.scalar else np.array([value])

    #: The slot of its DesignSpace's kept forced response (DesignSpace._evaluate_one), or None.
    _kept_forced = None

    @cached_property
    def forced(self):
        """:attr:`Evaluation.forced` of the forced system alone (the other systems are not built); of a
        design evaluated before, its amplitude and phase kept (copies)."""
        if "systems" not in self.__dict__:
            prog = self._space.program
            slot = self._kept_forced
            if slot is not None and slot[0] is not None:
                coords, amp, phase = slot[0]
                return ForcedResponse(coords, amp.copy(), phase.copy())
            for i, info in enumerate(prog.systems):
                if not info["unforced"]:
                    fr = prog.forced_one(self._outputs, i) or forced_response(prog.system_one(self._outputs, i))
                    if slot is not None:
                        slot[0] = (fr.coords, fr.amplitude.copy(), fr.phase_deg.copy())
                    return fr
        return Evaluation.forced.func(self)
