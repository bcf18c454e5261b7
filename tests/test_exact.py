"""The exact solutions, each checked against an independent computation."""

import inspect

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from soilsph import exact

LAM, DW, DT, R, PHI = 1e-6, 1.5e-6, 1e-8, 0.5, 2e-4
ROD = dict(diffusivity=0.01, half_width=0.5, strength=5.0)
HEAT = dict(diffusivity=LAM, radius=R, strength=PHI)
MOIST = dict(thermal_diffusivity=LAM, moisture_diffusivity=DW, thermal_moisture_diffusivity=DT, radius=R,
             strength=PHI)
EQUAL = {**MOIST, "moisture_diffusivity": LAM}
HELD = dict(boundary_radius=5.0)
STEADY = dict(thermal_diffusivity=LAM, radius=R, strength=PHI, **HELD)


@pytest.mark.parametrize("t", [0.1, 0.5, 1.5])
def test_rod_closed_form_matches_the_papers_double_integral(t):
    x = np.array([0.0, 0.3, 0.5, 0.55, 0.9, 1.4])
    a = exact.rod_temperature_rise(x, t, **ROD)
    b = exact.rod_temperature_rise_quadrature(x, t, **ROD)
    assert np.allclose(a, b, rtol=1e-9, atol=1e-12)


def radial_finite_volume(kappas, t_end, outer=6.0, cells=1200, steps=1500):
    """Independent check: cell-centred finite volumes in r, Crank-Nicolson in time, for
    theta (diffusivity kappas[0]) and w driven by D_T lap(theta) (diffusivity kappas[1]).
    ``t_end=None`` solves for the steady state directly."""
    dr = outer / cells
    rc = (np.arange(cells) + 0.5) * dr
    faces = np.arange(cells + 1) * dr
    vol = rc * dr
    flux = faces[1:-1] / dr  # between cell k and k+1
    main = np.zeros(cells)
    main[:-1] -= flux
    main[1:] -= flux
    main[-1] -= faces[-1] / (0.5 * dr)  # held at zero on the outer face
    lap = sp.diags([flux / vol[1:], main / vol, flux / vol[:-1]], [-1, 0, 1], format="csc")
    # The source's share of each cell, exactly.
    share = np.clip((np.minimum(faces[1:], R) ** 2 - np.minimum(faces[:-1], R) ** 2) / (faces[1:] ** 2 - faces[:-1] ** 2), 0, 1)
    src = PHI * share
    if t_end is None:
        theta = splu(lap).solve(-src / kappas[0])
        return rc, theta, splu(lap).solve(-DT * (lap @ theta) / kappas[1])
    dt = t_end / steps
    eye = sp.identity(cells, format="csc")
    lu_t = splu((eye - 0.5 * dt * kappas[0] * lap).tocsc())
    lu_w = splu((eye - 0.5 * dt * kappas[1] * lap).tocsc())
    theta = np.zeros(cells)
    w = np.zeros(cells)
    for _ in range(steps):
        new_theta = lu_t.solve(theta + 0.5 * dt * kappas[0] * (lap @ theta) + dt * src)
        rhs = w + 0.5 * dt * kappas[1] * (lap @ w) + 0.5 * dt * DT * (lap @ (theta + new_theta))
        w = lu_w.solve(rhs)
        theta = new_theta
    return rc, theta, w


@pytest.fixture(scope="module")
def five_days_fv():
    return radial_finite_volume((LAM, DW), 432000.0)


def test_cylinder_temperature_matches_finite_volumes(five_days_fv):
    rc, theta, _ = five_days_fv
    pick = rc <= 2.0
    ex = exact.cylinder_temperature_rise(rc[pick], 432000.0, **HEAT)
    assert np.max(np.abs(ex - theta[pick])) / ex.max() < 2e-5


def test_cylinder_moisture_matches_finite_volumes(five_days_fv):
    rc, _, w = five_days_fv
    pick = rc <= 2.0
    ex = exact.cylinder_moisture_change(rc[pick], 432000.0, **MOIST)
    assert np.max(np.abs(ex - w[pick])) / np.abs(ex).max() < 2e-4


def test_equal_diffusivities_match_finite_volumes():
    rc, _, w = radial_finite_volume((LAM, LAM), 432000.0)
    pick = rc <= 2.0
    ex = exact.cylinder_moisture_change(rc[pick], 432000.0, **EQUAL)
    assert np.max(np.abs(ex - w[pick])) / np.abs(ex).max() < 2e-4


def test_equal_diffusivity_limit_is_continuous():
    r = np.linspace(0, 2, 11)
    at = exact.cylinder_moisture_change(r, 432000.0, **EQUAL)
    # The mean of the general formula on either side differs from the limit by O(delta^2).
    delta = 1e-3
    near = 0.5 * sum(exact.cylinder_moisture_change(r, 432000.0, **{**EQUAL, "moisture_diffusivity": LAM * (1 + s * delta)})
                     for s in (-1, 1))
    assert np.max(np.abs(at - near)) < 1e-5 * np.max(np.abs(at))


def test_bounded_disk_equals_unbounded_plane_before_heat_reaches_the_edge():
    r = np.linspace(0, 2, 21)
    a = exact.finite_cylinder_temperature_rise(r, 432000.0, **HEAT, **HELD)
    b = exact.cylinder_temperature_rise(r, 432000.0, **HEAT)
    assert np.allclose(a, b, rtol=1e-8, atol=1e-10)
    wa = exact.finite_cylinder_moisture_change(r, 432000.0, **MOIST, **HELD)
    wb = exact.cylinder_moisture_change(r, 432000.0, **MOIST)
    assert np.allclose(wa, wb, rtol=1e-7, atol=1e-10)


def test_bounded_disk_in_blocks_of_radii_equals_it_at_once(monkeypatch):
    """A fine lattice's many radii go through the modes a block at a time (memory), with
    the same result; a last block shorter than the others included."""
    r = np.linspace(0, 5, 1000)  # blocks of 7 radii: the last one holds 6
    t = 600.0  # early: over a hundred modes
    whole = exact.finite_cylinder_temperature_rise(r, t, **HEAT, **HELD)
    modes = exact._bessel_modes(HELD["boundary_radius"], HEAT["diffusivity"], t).size
    monkeypatch.setattr(exact, "_MODE_BLOCK", 7 * modes)
    blocks = exact.finite_cylinder_temperature_rise(r, t, **HEAT, **HELD)
    assert modes > 100 and np.max(np.abs(blocks - whole)) <= 1e-12 * np.max(np.abs(whole))


def test_bounded_disk_tends_to_the_steady_state():
    r = np.linspace(0, 5, 26)
    late = 1e10
    steady_t = exact.steady_temperature_rise(r, **STEADY)
    assert np.allclose(exact.finite_cylinder_temperature_rise(r, late, **HEAT, **HELD), steady_t, rtol=1e-9, atol=1e-9)
    steady_w = exact.steady_moisture_change(r, **MOIST, **HELD)
    assert np.allclose(exact.finite_cylinder_moisture_change(r, late, **MOIST, **HELD), steady_w, rtol=1e-8, atol=1e-10)


def test_steady_state_solves_poisson_by_finite_volumes():
    rc, theta, w = radial_finite_volume((LAM, DW), None, outer=5.0, cells=4000)
    assert np.allclose(theta, exact.steady_temperature_rise(rc, **STEADY), rtol=1e-4, atol=1e-4)
    assert np.allclose(w, exact.steady_moisture_change(rc, **MOIST, **HELD), rtol=1e-4, atol=1e-6)


PUBLIC = [exact.rod_temperature_rise, exact.rod_temperature_rise_quadrature, exact.cylinder_temperature_rise,
          exact.cylinder_moisture_change, exact.steady_temperature_rise, exact.steady_moisture_change,
          exact.finite_cylinder_temperature_rise, exact.finite_cylinder_moisture_change,
          exact.moisture_from_temperature]


@pytest.mark.parametrize("fn", PUBLIC, ids=lambda f: f.__name__)
def test_physical_parameters_are_keyword_only(fn):
    # Several floats of the same unit in a row are easy to swap; by name they cannot be.
    params = list(inspect.signature(fn).parameters.values())
    positional = [p.name for p in params if p.kind is not p.KEYWORD_ONLY]
    assert positional in (["x", "t"], ["r", "t"], ["r"], ["theta_of"]), positional
    assert any(p.kind is p.KEYWORD_ONLY for p in params)


def test_positional_parameters_are_refused():
    with pytest.raises(TypeError):
        exact.cylinder_temperature_rise(np.array([0.0]), 1.0, LAM, R, PHI)
