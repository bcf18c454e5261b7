"""The drying cylinder: the paper's cylinder in a sand whose conductivity, heat capacity and
moisture diffusivity follow its water content (Johansen, C = C_dry + C_water w, van
Genuchten - Mualem, a D_T table), which has no exact transient.  Its reference is the
radial finite-volume solve of tests/finite_volumes.py (``radial_nonlinear``), checked here
against the linear one with constant laws and against itself under refinement, then
soilsph's nonlinear loops against it at 5 and 30 days."""

import math

import numpy as np
import pytest

from soilsph import parse_scenario, simulate
from soilsph.laws import CapacityLaw, JohansenLaw, Table, VanGenuchtenLaw

from finite_volumes import radial_composite, radial_nonlinear

R, W0, T0 = 0.5, 0.25, 20.0
DAYS = [432000.0, 2.592e6]  # 5 and 30 days
D_T = {"water_content": [0.0, 0.045, 0.1, 0.43], "value": [0.0, 0.0, 1.0e-8, 1.0e-8]}
MATERIAL = {"conductivity": {"johansen": {"porosity": 0.43, "quartz": 0.9, "soil": "coarse"}},
            "heat_capacity": {"dry": 1.14e6},
            "moisture_diffusivity": {"van_genuchten": {"soil": "sand"}},
            "thermal_moisture_diffusivity": D_T}
# 3e-5 K/s (q = 66 W/m^3, 52 W/m): the sand near the source dries from 0.25 to 0.16 in 30
# days, theta rising to 8.7 K, the water content staying where every law is smooth (above
# D_T's corner at 0.1).  The soil's drying feeds back (drier: less conductive, hotter,
# drier): at 4e-5 the source's soil dries to theta_r = 0.045, where D_T vanishes, within
# 30 days, at 5e-5 within 15.
STRENGTH = 3.0e-5
SPACING = R / 10
ARRANGEMENT = "rectangular"  # the best method for the cylinder (README); its source rule is the volume fraction
DOMAIN = 3.0
#: Cylinder.boundary_radius: the held layer's first particles half a spacing outside the domain.
EDGE = DOMAIN + 0.5 * SPACING


def _laws():
    """The laws as written (``exact``: van Genuchten's Se clamped to [0.01, 0.99] as the
    engine takes it), as callables of (w, theta)."""
    k, c = JohansenLaw(porosity=0.43, quartz=0.9, soil="coarse"), CapacityLaw(dry=1.14e6)
    d_w, d_t = VanGenuchtenLaw(soil="sand"), Table(**D_T)
    return dict(conductivity=lambda w, theta: k.exact(w), heat_capacity=lambda w, theta: c.exact(w),
                moisture_diffusivity=lambda w, theta: d_w.exact(w),
                thermal_moisture_diffusivity=lambda w, theta: d_t.exact(w))


def _power_density():
    """The source's strength is K/s at the initial state: q = strength C(w0), W/m^3."""
    return STRENGTH * float(CapacityLaw(dry=1.14e6).exact(W0))


def _relative_l2(numeric, reference, volume):
    """soilsph.results.relative_errors' L2: ||numeric - reference|| / ||reference||, volume-weighted."""
    return float(np.sqrt(np.sum(volume * (numeric - reference) ** 2) / np.sum(volume * reference**2)))


# -- the reference: against the linear solve, and against itself -------------------------------


def test_with_constant_laws_it_is_the_linear_radial_solve():
    """Constant callables: the same cells, faces and TR-BDF2 as radial_composite (D_T by
    its harmonic mean), so the same numbers to round-off, Newton's tolerance included."""
    k, c, d_w, d_t, q = 1.6, 2.2e6, 1.5e-6, 1e-8, 110.0
    r, theta, w = radial_composite(radii=[R, EDGE], spacing=0.025, power=q * math.pi * R**2, conductivities=[k, k],
                                   heat_capacities=[c, c], moisture_diffusivities=[d_w, d_w],
                                   thermal_moisture_diffusivities=[d_t, d_t], times=DAYS, steps=20,
                                   cross_mean="harmonic")
    laws = {name: (lambda value: lambda w, theta: np.full_like(w, value))(value) for name, value in
            (("conductivity", k), ("heat_capacity", c), ("moisture_diffusivity", d_w),
             ("thermal_moisture_diffusivity", d_t))}
    r2, theta2, w2 = radial_nonlinear(source_radius=R, outer_radius=EDGE, spacing=0.025, power_density=q,
                                      initial_water=W0, times=DAYS, steps=20, **laws)
    assert np.array_equal(r, r2)
    for t in DAYS:
        assert np.max(np.abs(theta2[t] - theta[t])) < 1e-10 * np.max(np.abs(theta[t]))
        assert np.max(np.abs(w2[t] - W0 - w[t])) < 1e-10 * np.max(np.abs(w[t]))


#: (spacing, steps per output interval), refined together: space and time are both second order.
LEVELS = ((R / 20, 25), (R / 40, 50), (R / 80, 100))


@pytest.fixture(scope="module")
def references():
    """The drying cylinder's reference at the three LEVELS (the finest is the one soilsph is
    compared with: its error, estimated below, is 5e-5 or less)."""
    return [radial_nonlinear(source_radius=R, outer_radius=EDGE, spacing=h, power_density=_power_density(),
                             initial_water=W0, times=DAYS, steps=n, **_laws()) for h, n in LEVELS]


def _coarsened(r, values):
    """Each pair of cells merged into the one cell of the coarser level that holds them
    (the faces at R are common to every level), by volume (r dr, dr the same)."""
    r, values = r.reshape(-1, 2), values.reshape(-1, 2)
    return np.sum(r * values, axis=1) / np.sum(r, axis=1)


def test_the_reference_converges_at_second_order_in_the_spacing_and_step(references):
    """No exact solution: the differences between successive levels, theta and w - w0 over
    r <= 4R at 5 and 30 days, fall by 4, and the finest's error estimated by Richardson (a
    third of its last difference) is below 1e-4.  Measured: orders 2.000 to 2.002; the
    estimate 1.4e-5 to 2.8e-5 (theta), 4.5e-5 to 5.5e-5 (w)."""
    differences = []
    for (r, theta, w), (r_fine, theta_fine, w_fine) in zip(references, references[1:]):
        near = r <= 4 * R
        row = []
        for t in DAYS:
            for coarse, fine in ((theta[t], theta_fine[t]), (w[t] - W0, w_fine[t] - W0)):
                row.append(_relative_l2(coarse[near], _coarsened(r_fine, fine)[near], r[near]))
        differences.append(row)
    differences = np.array(differences)
    orders = np.log2(differences[0] / differences[1])
    assert np.all(np.abs(orders - 2.0) < 0.1) and np.all(differences[1] / 3 < 1e-4), (differences, orders)


def test_the_sand_dries_where_every_law_is_smooth(references):
    r, theta, w = references[-1]
    assert 8.0 < theta[DAYS[-1]].max() < 10.0
    assert 0.1 < w[DAYS[-1]].min() < 0.2 and np.all(w[DAYS[-1]] <= W0 + 0.01)


# -- soilsph against the reference ---------------------------------------------------------------


@pytest.fixture(scope="module")
def errors(references):
    """soilsph's cylinder at R/10 by the best method (rectangular, volume fraction, corrected;
    rkl2 at an hour's step, whose error lies four digits below the spacing's: at half the step
    the errors agree to 3 digits), theta and w - w0 over r <= 4R, relative L2 against the finest
    reference interpolated to the particles' radii: {(field, t): error}."""
    sc = parse_scenario({
        "scene": "cylinder", "material": MATERIAL, "initial": {"temperature": T0, "moisture": W0},
        "source": {"radius": R, "strength": STRENGTH}, "domain": {"radius": DOMAIN},
        "particles": {"arrangement": ARRANGEMENT, "spacing": SPACING, "kernel": "gaussian", "smoothing_ratio": 1.0,
                      "operator": "corrected"},
        "time": {"end": DAYS[-1], "outputs": DAYS, "integrator": "rkl2", "step": 3600.0}})
    assert not sc.is_linear and sc.boundary_radius(SPACING) == EDGE
    ds = simulate(sc, exact=False)
    r_fv, theta_fv, w_fv = references[-1]
    r = ds.r.values
    near = r <= 4 * R
    volume = ds.volume.values[near]
    out = {}
    for k, t in enumerate(DAYS):
        assert float(ds.time[k]) == t
        out["theta", t] = _relative_l2((ds.temperature.values[k] - T0)[near],
                                       np.interp(r[near], r_fv, theta_fv[t]), volume)
        out["w", t] = _relative_l2((ds.moisture.values[k] - W0)[near], np.interp(r[near], r_fv, w_fv[t] - W0), volume)
    return out


def test_soilsph_heats_the_drying_sand_as_the_reference(errors):
    """theta within the issue's 3e-3 at R/10.  Measured: 9.6e-4 (5 days), 7.5e-4 (30 days),
    order 1.6-2.0 from R/5 to R/20; on the annular arrangement 2.9e-3, 1.9e-3."""
    assert all(errors["theta", t] < 3e-3 for t in DAYS), errors


def test_soilsph_dries_the_sand_as_the_reference(errors):
    """w - w0 within the issue's 3e-3 at R/10.  Measured: 1.74e-3 (5 days), 2.65e-3 (30
    days), order 1.9-2.0 from R/5 to R/20; on the annular arrangement 4.9e-3 and 5.0e-3,
    where linear ground's own w error at R/10 is already 4.4e-3 (5 days)."""
    assert all(errors["w", t] < 3e-3 for t in DAYS), errors
