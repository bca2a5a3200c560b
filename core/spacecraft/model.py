"""The Etkin two-rod gravity-gradient satellite (docs/model.md sections 2-3, 6).

Production goes through one path: the paper's spacecraft is a description
(configs/presets/*.toml) that the general linearizer of :mod:`ggopt.core.spacecraft.linear`
linearizes like any other. The paper's Eqs. (26)-(27), typed in below
(:func:`longitudinal_system`, :func:`lateral_system`, :func:`inertias`,
:func:`paper_systems`), are kept as the test oracle the general path is
checked against (to 1e-12, tests/test_linearize.py), and for the figures'
derived constants (sigma_p).

Nondimensional units: masses in m_b, lengths in a, inertias in m_b a^2, the
orbit angle gamma as the independent variable (omega_0 = 1). Every function
is batch-first: it takes a dict of (N,) arrays (a validated design,
:func:`ggopt.core.spacecraft.linear.design_batch`) and returns (N, ...) arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .system import Block, SecondOrderSystem

__all__ = [
    "Inertias",
    "inertias",
    "rigid_pitch_detuning",
    "rigid_forced_pitch",
    "longitudinal_system",
    "lateral_system",
    "paper_systems",
    "LONGITUDINAL_COORDS",
    "LATERAL_COORDS",
]

LONGITUDINAL_COORDS = ("theta", "alpha", "beta")
LATERAL_COORDS = ("phi", "psi", "kappa", "lambda")

# Symmetry splits (docs/model.md section 6): the rods move together (alpha = beta,
# kappa = lambda: antisymmetric, rotates the body) or opposite (symmetric).
_LONG_BLOCKS = (
    Block("antisymmetric", np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])),
    Block("symmetric", np.array([[0.0], [1.0], [-1.0]])),
)
_LAT_BLOCKS = (
    Block(
        "antisymmetric",
        np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]),
    ),
    Block("symmetric", np.array([[0.0], [0.0], [1.0], [-1.0]])),
)


@dataclass(frozen=True)
class Inertias:
    """The constants of Eqs. (21), (23) and (26)-(27), each an (N,) array.

    All inertias in m_b a^2, dampings in m_b a^2 omega_0 (nondimensional).
    """

    B: np.ndarray  #: total inertia about y (pitch)
    B1: np.ndarray  #: B' + m' b (a + b), Eq. (21); equals A1
    B2: np.ndarray  #: B' + m' b^2 (1 - m'/m), Eq. (21); equals A2
    B3: np.ndarray  #: (m'/m) m' b^2, Eq. (21); equals A3
    B4: np.ndarray  #: A - C of the whole spacecraft, Eq. (26)
    A: np.ndarray  #: total inertia about x (roll)
    C: np.ndarray  #: total inertia about z (yaw)
    E: np.ndarray  #: A_b - B_b + C_b, body and coupler only, Eq. (25)
    F: np.ndarray  #: 4 (A - E), Eq. (25)
    G1: np.ndarray  #: Gamma_1 = gamma1 B_b, hinge pitch damping
    G2: np.ndarray  #: Gamma_2 = gamma2 A_b0, hinge roll damping


def inertias(p: dict[str, np.ndarray]) -> Inertias:
    """Evaluate the constants of the equations of motion (docs/model.md sections 2-4).

    Parameters
    ----------
    p : dict of str to ndarray, shape (N,)
        Every design key of docs/model.md section 4, already validated.

    Returns
    -------
    Inertias
    """
    b, bp, mu = p["b_a"], p["bp_a"], p["mu"]
    I = p["i_hat"] * p["A_b0"]  # coupler inertia, normalized by A_b0 (section 4)
    A_b = p["A_b0"] + I  # the coupler adds I about x and z, nothing about y
    B_b = p["B_b0"]
    C_b = p["C_b0"] + I

    m1 = 2.0 * mu * b  # m', one pitch-roll rod
    Bp = m1 * b * b / 3.0  # A' = B', centroidal inertia of a rod
    m2 = 2.0 * mu * bp  # m'', one yaw stabilizer rod
    C_ys = 2.0 * m2 * (bp * bp / 3.0 + (1.0 + bp) ** 2)  # both yaw rods, about y and z
    m = 1.0 + 2.0 * m1 + 2.0 * m2  # total mass

    rods = 2.0 * (Bp + m1 * (1.0 + b) ** 2)  # both pitch-roll rods about the mass center
    B1 = Bp + m1 * b * (1.0 + b)
    B2 = Bp + m1 * b * b * (1.0 - m1 / m)
    B3 = (m1 / m) * m1 * b * b
    A = A_b + rods
    C = C_b + C_ys
    E = A_b - B_b + C_b
    return Inertias(
        B=B_b + rods + C_ys,
        B1=B1,
        B2=B2,
        B3=B3,
        B4=A - C,
        A=A,
        C=C,
        E=E,
        F=4.0 * (A - E),
        G1=p["gamma1"] * B_b,
        G2=p["gamma2"] * p["A_b0"],
    )


def rigid_pitch_detuning(p: dict[str, np.ndarray]) -> np.ndarray:
    """``3 sigma_p - 1``, sigma_p = B4/B: the rods locked to the body (gamma1 -> inf).

    The rigid spacecraft pitches at sqrt(3 sigma_p) per radian of orbit
    angle and the eccentricity forcing is at 1, so this is the squared
    frequency's detuning from the forcing: zero at the rods-locked resonance
    (docs/model.md section 3, rigid limit).

    Parameters
    ----------
    p : dict of str to ndarray, shape (N,)
        Every design key, already validated.

    Returns
    -------
    ndarray, shape (N,)
    """
    c = inertias(p)
    return 3.0 * c.B4 / c.B - 1.0


def rigid_forced_pitch(p: dict[str, np.ndarray]) -> np.ndarray:
    """|theta0|/e of the rigid spacecraft (rods locked): ``2 / (3 sigma_p - 1)``, rad per unit e.

    The limit of the forced pitch as gamma1 -> inf, the classical rigid-body
    result (docs/model.md section 3; section 8, Beletsky's equation).

    Parameters
    ----------
    p : dict of str to ndarray, shape (N,)
        Every design key, already validated.

    Returns
    -------
    ndarray, shape (N,)
        Signed: negative below the resonance (3 sigma_p < 1).
    """
    return 2.0 / rigid_pitch_detuning(p)


def _stack(rows) -> np.ndarray:
    """Stack nested lists of (N,) arrays or scalars into an (N, r, c) array."""
    n = next(np.shape(x)[0] for row in rows for x in row if np.ndim(x))
    out = np.empty((n, len(rows), len(rows[0])))
    for i, row in enumerate(rows):
        for j, x in enumerate(row):
            out[:, i, j] = x
    return out


def longitudinal_system(p: dict[str, np.ndarray], c: Inertias | None = None) -> SecondOrderSystem:
    """Pitch equations, q = (theta, alpha, beta) (docs/model.md section 3, Eq. 26).

    theta is the body pitch, alpha and beta the pitch of the upper and lower
    rod relative to the body (rad). The forcing by orbit eccentricity is
    f = -2 e sin(gamma) (B, B1, B1), i.e. F = -2 M[:, :, 0] with
    f = e Im(F e^{i gamma}).
    """
    c = inertias(p) if c is None else c
    z = 0.0
    M = _stack([[c.B, c.B1, c.B1], [c.B1, c.B2, c.B3], [c.B1, c.B3, c.B2]])
    D = _stack([[z, z, z], [z, c.G1, z], [z, z, c.G1]])
    K = _stack(
        [[3 * c.B4, 3 * c.B1, 3 * c.B1], [3 * c.B1, 3 * c.B1, z], [3 * c.B1, z, 3 * c.B1]]
    )
    forcing = (-2.0 * M[:, :, 0]).astype(complex)
    return SecondOrderSystem("longitudinal", LONGITUDINAL_COORDS, M, D, K, forcing, _LONG_BLOCKS)


def lateral_system(p: dict[str, np.ndarray], c: Inertias | None = None) -> SecondOrderSystem:
    """Roll-yaw equations, q = (phi, psi, kappa, lambda) (docs/model.md section 3, Eq. 27).

    phi and psi are the body roll and yaw, kappa and lambda the roll of the
    upper and lower rod relative to the body (rad). E couples roll and yaw
    through Coriolis terms (the gyroscopic, skew part of D). No first-order
    eccentricity forcing.
    """
    c = inertias(p) if c is None else c
    z = 0.0
    A1, A2, A3 = c.B1, c.B2, c.B3
    M = _stack([[c.A, z, A1, A1], [z, c.C, z, z], [A1, z, A2, A3], [A1, z, A3, A2]])
    D = _stack([[z, -c.E, z, z], [c.E, z, z, z], [z, z, c.G2, z], [z, z, z, c.G2]])
    K = _stack(
        [
            [c.F, z, 4 * A1, 4 * A1],
            [z, c.C - c.E, z, z],
            [4 * A1, z, 3 * A1 + A2, A3],
            [4 * A1, z, A3, 3 * A1 + A2],
        ]
    )
    return SecondOrderSystem("lateral", LATERAL_COORDS, M, D, K, None, _LAT_BLOCKS)


def paper_systems(group: str, p: dict[str, np.ndarray]) -> tuple[SecondOrderSystem, ...]:
    """The oracle: the systems of a group straight from Eqs. (26)-(27) (docs/model.md section 3)."""
    c = inertias(p)
    if group == "longitudinal":
        return (longitudinal_system(p, c),)
    if group == "lateral":
        return (lateral_system(p, c),)
    return (longitudinal_system(p, c), lateral_system(p, c))
