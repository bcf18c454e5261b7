"""The Dataset (soilsph.results): the exact solution stored beside the numerical one, the
error variables' definitions, and every global attribute declared with its units."""

import numpy as np
import pytest

from soilsph import exact, simulate
from soilsph.variables import ATTRIBUTES

from conftest import cylinder, rod

@pytest.fixture(scope="module")
def rod_run():
    sc = rod(particles={"spacing": 0.02}, time={"end": 0.2, "outputs": [0.1, 0.2], "step": None})
    return sc, simulate(sc)


@pytest.fixture(scope="module")
def cylinder_run():
    sc = cylinder(domain={"radius": 1.5}, particles={"spacing": 0.1},
                  time={"end": 86400.0, "outputs": [43200.0, 86400.0]})
    return sc, simulate(sc)


def test_rod_stores_its_exact_temperature_and_no_moisture(rod_run):
    sc, ds = rod_run
    m, s = sc.material, sc.source
    assert ds.temperature_exact.dims == ds.temperature.dims
    assert ds.temperature_exact.attrs["units"] == ds.temperature.attrs["units"] == "degC"
    for k, t in enumerate(ds.time.values):
        theta = exact.rod_temperature_rise(ds.x.values, t, diffusivity=m.thermal_diffusivity,
                                           half_width=s.half_width, strength=s.strength)
        np.testing.assert_allclose(ds.temperature_exact.values[k], sc.initial.temperature + theta, rtol=0, atol=1e-13)
    assert "moisture_exact" not in ds


def test_cylinder_stores_both_exact_fields_of_the_held_disk(cylinder_run):
    sc, ds = cylinder_run
    m, s = sc.material, sc.source
    held = dict(radius=s.radius, strength=s.strength, boundary_radius=ds.attrs["exact_boundary_radius"])
    t = float(ds.time[-1])
    theta = exact.finite_cylinder_temperature_rise(ds.r.values, t, diffusivity=m.thermal_diffusivity, **held)
    w = exact.finite_cylinder_moisture_change(ds.r.values, t, thermal_diffusivity=m.thermal_diffusivity,
                                              moisture_diffusivity=m.moisture_diffusivity,
                                              thermal_moisture_diffusivity=m.thermal_moisture_diffusivity, **held)
    np.testing.assert_allclose(ds.temperature_exact.values[-1], sc.initial.temperature + theta, rtol=1e-14)
    np.testing.assert_allclose(ds.moisture_exact.values[-1], sc.initial.moisture + w, rtol=1e-14)
    assert ds.moisture_exact.dims == ds.moisture.dims and ds.moisture_exact.attrs["units"] == "1"


def test_stored_errors_follow_from_the_stored_exact_fields(cylinder_run):
    # The error variables' comment is the formula; this is it, evaluated from the file alone.
    sc, ds = cylinder_run
    region = ds.r.values <= 2.0
    v = ds.volume.values[region]
    for field, base in (("temperature", sc.initial.temperature), ("moisture", sc.initial.moisture)):
        num = ds[field].values[:, region] - base
        ref = ds[f"{field}_exact"].values[:, region] - base
        l2 = np.sqrt(np.sum(v * (num - ref) ** 2, axis=1) / np.sum(v * ref**2, axis=1))
        mx = np.abs(num - ref).max(axis=1) / np.abs(ref).max(axis=1)
        np.testing.assert_allclose(ds[f"{field}_error_l2"].values, l2, rtol=1e-12)
        np.testing.assert_allclose(ds[f"{field}_error_max"].values, mx, rtol=1e-12)
        comment = ds[f"{field}_error_l2"].attrs["comment"]
        assert "sum_i V_i" in comment and "r <= 2 m" in comment and f"{field}_exact" in comment
        assert "max_i" in ds[f"{field}_error_max"].attrs["comment"]


def test_every_global_attribute_is_declared_and_its_units_listed(cylinder_run):
    _, ds = cylinder_run
    assert set(ds.attrs) - {"attribute_units"} <= set(ATTRIBUTES)
    listed = dict(item.split(": ") for item in ds.attrs["attribute_units"].split("; "))
    assert listed == {k: ATTRIBUTES[k].units for k in ds.attrs if k in ATTRIBUTES and ATTRIBUTES[k].units}
    assert listed["solve_wall_time"] == "s" and listed["exact_boundary_radius"] == "m"


def test_an_undeclared_attribute_is_refused():
    from soilsph.variables import global_attrs

    with pytest.raises(KeyError, match="undeclared"):
        global_attrs(title="x", wall_clock="3 s")

