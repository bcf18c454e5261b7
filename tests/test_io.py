import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

from soilsph import read, simulate, write
from soilsph.scenario import scenario_from_json
from soilsph.variables import VARIABLES

from conftest import rod


@pytest.fixture(scope="module")
def rod_result():
    sc = rod(particles={"spacing": 0.02}, time={"end": 0.2, "outputs": [0.1, 0.2]})
    return sc, simulate(sc)


@pytest.fixture(scope="module")
def cylinder_result():
    from conftest import cylinder
    sc = cylinder(domain={"radius": 1.5}, particles={"spacing": 0.1},
                  time={"end": 3600.0, "outputs": [1800.0, 3600.0], "integrator": "euler", "step": None})
    return sc, simulate(sc)


def test_heat_only_scene_stores_no_moisture(rod_result):
    _, ds = rod_result
    assert "moisture" not in ds and "y" not in ds.coords
    assert not any("moisture" in v for v in ds.variables)
    assert ds.volume.attrs["units"] == "m"


def test_cylinder_has_both_fields_and_radius(cylinder_result):
    _, ds = cylinder_result
    assert set(ds.dims) == {"time", "particle"}
    for name in ("temperature", "moisture", "volume"):
        assert name in ds
    for name in ("x", "y", "r", "time"):
        assert name in ds.coords
    assert np.allclose(ds.r, np.hypot(ds.x, ds.y))
    assert ds.volume.attrs["units"] == "m2"


def test_every_variable_carries_the_declared_units(cylinder_result):
    _, ds = cylinder_result
    for name in ds.variables:
        if name in VARIABLES and name != "volume":
            assert ds[name].attrs["units"] == VARIABLES[name].units
            assert ds[name].attrs["long_name"] == VARIABLES[name].long_name
        assert "units" in ds[name].attrs or name == "particle", name


def test_result_says_how_it_was_made_and_reruns_from_its_attrs(rod_result, tmp_path):
    sc, ds = rod_result
    path = write(ds, tmp_path / "rod.nc")
    back = read(path)
    assert back.attrs["Conventions"].startswith("CF")
    assert back.attrs["software_version"]
    assert back.attrs["solve_wall_time"] > 0
    again = scenario_from_json(back.attrs["scenario"])
    assert again == sc
    np.testing.assert_array_equal(simulate(again).temperature.values, back.temperature.values)
    with xr.open_dataset(path, engine="netcdf4") as raw:
        assert raw.temperature.encoding.get("zlib")


def test_failed_write_leaves_nothing(rod_result, tmp_path, monkeypatch):
    _, ds = rod_result
    target = tmp_path / "rod.nc"

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", boom)
    with pytest.raises(OSError):
        write(ds, target)
    assert list(tmp_path.iterdir()) == []


def test_killed_run_leaves_no_result(tmp_path):
    """A run killed mid-solve leaves neither the result nor a partial file."""
    import yaml
    from conftest import scene_dict
    d = scene_dict("rod")
    d["particles"]["spacing"] = 0.0005
    d["time"] = {"end": 1.5, "outputs": [1.5], "step": 1e-6}
    scen = tmp_path / "long.yaml"
    scen.write_text(yaml.safe_dump(d))
    out = tmp_path / "out" / "long.nc"
    proc = subprocess.Popen([sys.executable, "-m", "soilsph.cli", "run", str(scen), "-o", str(out), "-q"])
    time.sleep(4.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not out.exists()
    assert not out.parent.exists() or list(out.parent.iterdir()) == []
