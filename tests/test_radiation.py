"""Radiation force laws and the rod trim (docs/solar.md sections 1-4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ggopt.core.errors import DesignError
from ggopt.core.environment.radiation import (ABSORBING, SOLAR_PRESSURE, Optics, cylinder_force_per_length,
                                  in_cylindrical_shadow, plate_force, rod_trim, rod_trim_closed_form,
                                  sphere_force)

RNG = np.random.default_rng(20261214)
OPTICS = [ABSORBING, Optics(0.0, 1.0, 0.0), Optics(0.0, 0.0, 1.0), Optics(0.2, 0.5, 0.3)]


def test_pressure_is_flux_over_c():
    """docs/solar.md section 1: 1361 W/m^2 / c, about 4.54e-6 N/m^2."""
    assert SOLAR_PRESSURE == pytest.approx(4.5398e-6, rel=1e-4)


@pytest.mark.parametrize("optics", OPTICS)
def test_cylinder_law_equals_the_plate_law_integrated_over_facets(optics):
    """Eq. (2.2) against Eq. (2.1) summed over 20000 facets of the surface (an independent formulation)."""
    n_facets = 20000
    phi = (np.arange(n_facets) + 0.5) * 2 * math.pi / n_facets
    for _ in range(5):
        t = RNG.normal(size=3)
        t /= np.linalg.norm(t)
        u = RNG.normal(size=3)
        e1 = np.cross(t, RNG.normal(size=3))
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(t, e1)
        d = 0.02
        normals = np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2
        area = (d / 2) * (2 * math.pi / n_facets)  # per unit length
        summed = plate_force(np.broadcast_to(u, normals.shape), normals, area, optics).sum(axis=0)
        law = cylinder_force_per_length(u, t, d, optics)
        np.testing.assert_allclose(law, summed, rtol=0, atol=1e-7 * np.abs(law).max() + 1e-18)


@pytest.mark.parametrize("optics", OPTICS)
def test_sphere_law_equals_the_plate_law_integrated(optics):
    """Eq. (2.3) against Eq. (2.1) summed over a fine latitude-longitude mesh of the sphere."""
    n = 800
    th = (np.arange(n) + 0.5) * math.pi / n
    ph = (np.arange(2 * n) + 0.5) * math.pi / n
    T, P = np.meshgrid(th, ph, indexing="ij")
    normals = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], axis=-1).reshape(-1, 3)
    r = 0.5
    areas = (r**2 * np.sin(T) * (math.pi / n) ** 2).reshape(-1, 1)
    u = np.array([0.3, -0.4, 0.866])
    f = (plate_force(np.broadcast_to(u, normals.shape), normals, 1.0, optics) * areas).sum(axis=0)
    np.testing.assert_allclose(sphere_force(u, r, optics), f, rtol=2e-5)


def test_no_force_along_the_axis_and_none_from_behind():
    """Sunlight along a cylinder's axis gives no force; a plate lit from behind gives none (Eqs. 2.1-2.2)."""
    for optics in OPTICS:
        np.testing.assert_array_equal(cylinder_force_per_length([0, 0, 1.0], [0, 0, 1.0], 0.01, optics), 0.0)
        np.testing.assert_array_equal(plate_force([0, 0, 1.0], [0, 0, 1.0], 1.0, optics), 0.0)


def test_absorbing_plate_facing_the_sun():
    """An absorbing plate facing the sun feels P A along the light (Eq. 2.1 with cos theta = 1)."""
    np.testing.assert_allclose(plate_force([1.0, 0, 0], [-1.0, 0, 0], 2.0), [2 * SOLAR_PRESSURE, 0, 0], rtol=1e-15)
    # a mirror doubles it
    np.testing.assert_allclose(plate_force([1.0, 0, 0], [-1.0, 0, 0], 2.0, Optics(0, 1, 0)),
                               [4 * SOLAR_PRESSURE, 0, 0], rtol=1e-15)


@pytest.mark.parametrize("bad", [(0.5, 0.5, 0.5), (-0.1, 0.6, 0.5), (math.nan, 0, 1.0)])
def test_optics_fractions_are_checked(bad):
    """Fractions must be in [0, 1] and sum to 1 (docs/solar.md section 2)."""
    with pytest.raises(DesignError, match="optics"):
        Optics(*bad)


def test_cylindrical_shadow():
    """Behind the Earth within its radius is in shadow; beside it, or sunward, is not (docs/solar.md section 3)."""
    sun = [1.0, 0, 0]
    pts = np.array([[-7000.0, 0, 0], [-7000.0, 6000, 0], [-7000.0, 6500, 0], [7000.0, 0, 0], [0, 7000.0, 0]])
    np.testing.assert_array_equal(in_cylindrical_shadow(pts, sun, 6378.137), [True, True, False, False, False])


ROD = dict(length=30.5, mass_per_length=0.016, diameter=0.0127)


@pytest.mark.parametrize("omega0", [1.1e-3, 4.35e-4, 7.29e-5])
def test_trim_matches_the_closed_form(omega0):
    """Absorbing rod hinged at the mass centre, sun across it: Eq. (4.4) to 1e-10."""
    exact = rod_trim_closed_form(omega0=omega0, **ROD)
    got = rod_trim(omega0=omega0, **ROD)
    assert got.exists
    assert got.angle == pytest.approx(exact, rel=1e-10, abs=1e-12)
    assert got.gravity_moment + got.radiation_moment + got.spring_moment == pytest.approx(0, abs=1e-12 * abs(got.gravity_moment))


def test_no_radiation_no_trim():
    """With no pressure the rod hangs along the vertical (docs/solar.md section 4)."""
    assert rod_trim(omega0=1e-3, pressure=0.0, **ROD).angle == 0.0


def test_spring_reduces_the_trim_monotonically_and_a_rigid_hinge_holds_it():
    """docs/solar.md section 4.3: more stiffness, less trim; infinite stiffness, none."""
    omega0 = 7.29e-5
    angles = [rod_trim(omega0=omega0, stiffness=k, **ROD).angle for k in (0.0, 1e-7, 1e-6, 1e-5, 1e-4)]
    assert all(a > b for a, b in zip(angles, angles[1:]))
    assert rod_trim(omega0=omega0, stiffness=math.inf, **ROD).angle == 0.0


def test_trim_is_first_order_in_the_pressure_when_small():
    """Small trim: delta ~ P d / (2 mu omega0^2 L), so halving P halves it to O(delta^3) (Eq. 4.4)."""
    a = rod_trim(omega0=1.1e-3, **ROD).angle
    b = rod_trim(omega0=1.1e-3, pressure=SOLAR_PRESSURE / 2, **ROD).angle
    assert a < 0.05
    assert b / a == pytest.approx(0.5, rel=2 * a**2)


def test_hinge_offset_stiffens_the_rod():
    """A hinge below the mass centre adds a gravity moment 3 omega0^2 mu a L^2/2 sin(delta) (Eq. 4.1): less trim."""
    assert rod_trim(omega0=1e-4, hinge_offset=1.0, **ROD).angle < rod_trim(omega0=1e-4, **ROD).angle


@pytest.mark.parametrize("key, value", [("length", 0.0), ("mass_per_length", -1.0), ("diameter", -0.01),
                                        ("omega0", math.nan), ("stiffness", -1.0)])
def test_bad_rod_data_names_the_parameter(key, value):
    """A one-line error naming the parameter and its valid range."""
    kw = dict(omega0=1e-3, **ROD)
    kw[key] = value
    with pytest.raises(DesignError, match=key):
        rod_trim(**kw)
