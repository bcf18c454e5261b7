"""The driver (soilsph.run): progress reported in what each integrator advances, and the
default steps it takes."""

import numpy as np
import pytest

from soilsph import simulate
from soilsph.run import _Progress

from conftest import cylinder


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
