"""The driver's dataset: the exact solution stored beside the numerical one, the error
variables' definitions, and progress reported in what each integrator advances."""

import numpy as np
import pytest

from soilsph import exact, simulate
from soilsph.run import _Progress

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


class _Recorder:
    """Stands in for tqdm: what a bar was opened with and where it got to."""

    def __init__(self, opened, stage, total, unit):
        self.n = 0
        opened.append(self)
        self.stage, self.total, self.unit, self.updates = stage, total, unit, []

    def update(self, dn):
        self.n += dn
        self.updates.append(self.n)

    def close(self):
        pass


@pytest.fixture
def bars(monkeypatch):
    opened = []
    monkeypatch.setattr(_Progress, "_open", staticmethod(lambda *a: _Recorder(opened, *a)))
    return opened


def test_krylov_progress_counts_basis_vectors_not_simulated_time(bars):
    sc = cylinder(domain={"radius": 1.5}, particles={"spacing": 0.1},
                  time={"end": 864000.0, "outputs": [21600.0, 864000.0], "integrator": "krylov"})
    ds = simulate(sc, progress=True)
    build, total = bars
    assert [b.unit for b in bars] == [" vectors", " vectors"]
    assert build.total is None  # when the basis converges is not known ahead: no estimate
    assert total.total == ds.attrs["steps"] and total.n == ds.attrs["steps"]
    assert build.n >= ds.attrs["steps"]


def test_time_steppers_progress_in_simulated_time(bars):
    sc = cylinder(domain={"radius": 1.5}, particles={"spacing": 0.1},
                  time={"end": 86400.0, "outputs": [43200.0, 86400.0], "integrator": "euler"})
    simulate(sc, progress=True)
    (bar,) = bars
    assert bar.unit == "s(sim)" and bar.total == 86400.0 and bar.n == pytest.approx(86400.0)


def test_rkl2_default_step_is_accurate_from_the_first_output():
    # 100 explicit limits alone made the first quarter day one step, 4e-2 wrong in theta.
    outputs = [21600.0, 43200.0, 86400.0, 432000.0]
    base = dict(domain={"radius": 2.0}, particles={"spacing": 0.1})
    sc = cylinder(**base, time={"end": outputs[-1], "outputs": outputs, "integrator": "rkl2"})
    ds = simulate(sc)
    ref = simulate(cylinder(**base, time={"end": outputs[-1], "outputs": outputs, "integrator": "krylov"}))
    v = ds.volume.values
    for field, base_value, bound in (("temperature", 20.0, 1e-3), ("moisture", 0.25, 5e-3)):
        num, exact_in_time = ds[field].values - base_value, ref[field].values - base_value
        err = np.sqrt(np.sum(v * (num - exact_in_time) ** 2, axis=1) / np.sum(v * exact_in_time**2, axis=1))
        assert err.max() < bound, (field, err)
    assert ds.attrs["steps"] >= 16 * len(outputs)


def test_rkl2_given_step_is_taken_as_given():
    sc = cylinder(domain={"radius": 1.5}, particles={"spacing": 0.1},
                  time={"end": 86400.0, "outputs": [86400.0], "integrator": "rkl2", "step": 86400.0})
    assert simulate(sc).attrs["steps"] == 1
