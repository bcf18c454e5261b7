import os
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

from conftest import ROOT, rod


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


# A real dataset big enough (32 MB, incompressible) that its write takes a while,
# written by the ``particles`` command, so the CLI's signal handling is the one at work.
BIG_WRITE = """
import importlib
import sys
import numpy as np
import xarray as xr
from soilsph import cli
big = xr.Dataset({f"v{i}": ("particle", np.random.default_rng(i).random(1_000_000)) for i in range(4)})
importlib.import_module("soilsph.results").particle_dataset = lambda scenario: big
sys.exit(cli.main(["particles", sys.argv[1], "-o", sys.argv[2]]))
"""


def _has_data(directory, pattern):
    try:
        return any(p.stat().st_size > 0 for p in directory.glob(pattern))
    except FileNotFoundError:
        return False


def _stop_during_write(tmp_path, signum):
    """Start the big write, send ``signum`` once its temporary has data, and wait."""
    import yaml
    from conftest import scene_dict
    scen = tmp_path / "rod.yaml"
    scen.write_text(yaml.safe_dump(scene_dict("rod")))
    out = tmp_path / "out" / "big.nc"
    # The child starts with a stop signal at its default: under nohup this run inherits
    # SIGHUP ignored, which the CLI rightly keeps ignored (test_cli), and the write would
    # finish.  (SIGKILL has no disposition to set.)
    reset = None if signum == signal.SIGKILL else (lambda: signal.signal(signum, signal.SIG_DFL))
    proc = subprocess.Popen([sys.executable, "-c", BIG_WRITE, str(scen), str(out)], stderr=subprocess.PIPE, text=True,
                            preexec_fn=reset)
    pattern = f".big.nc.*.{proc.pid}.soilsph-tmp"
    deadline = time.monotonic() + 120
    while not _has_data(out.parent, pattern):
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() < deadline
        time.sleep(0.001)
    proc.send_signal(signum)
    return proc, proc.communicate(timeout=120)[1], out, pattern


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_a_stop_signal_during_the_write_leaves_neither_result_nor_temporary(tmp_path, signum):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "big.nc").write_text("old")
    proc, err, out, _ = _stop_during_write(tmp_path, signum)
    assert proc.returncode == 128 + signum
    assert err.count("\n") == 1 and signal.Signals(signum).name in err and "Traceback" not in err
    assert out.read_text() == "old" and os.listdir(out.parent) == ["big.nc"]


def test_a_kill_during_the_write_leaves_a_named_temporary_that_the_next_write_removes(tmp_path, rod_result):
    proc, _, out, pattern = _stop_during_write(tmp_path, signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    left = list(out.parent.glob(pattern))
    assert len(left) == 1 and not out.exists()  # named for what it is, with the killed PID
    write(rod_result[1], out)
    assert os.listdir(out.parent) == ["big.nc"]
    assert read(out).sizes == rod_result[1].sizes


FILE_SIZE_LIMIT = """
import resource, signal, subprocess, sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # ignored, so the write gets EFBIG instead
resource.setrlimit(resource.RLIMIT_FSIZE, (65536, 65536))
sys.exit(subprocess.run(sys.argv[1:]).returncode)
"""


def test_the_file_size_limit_ends_in_one_line_the_old_file_kept_and_no_temporary(tmp_path):
    out = tmp_path / "particles.nc"
    out.write_text("old")
    scene = ROOT / "config" / "scenes" / "cylinder.yaml"  # 31,400 particles: a few hundred kB
    proc = subprocess.run([sys.executable, "-c", FILE_SIZE_LIMIT, sys.executable, "-m", "soilsph.cli",
                           "particles", str(scene), "-o", str(out)],
                          capture_output=True, text=True, env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
    assert proc.returncode == 3, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert f"cannot write {out}: the file-size limit of 65536 bytes was reached" in proc.stderr
    assert out.read_text() == "old" and os.listdir(tmp_path) == ["particles.nc"]
