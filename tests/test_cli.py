import json
import subprocess
import sys

import pytest
import xarray as xr

from soilsph.cli import main

from conftest import SCENES, scene_dict
import yaml


def write_yaml(path, data):
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture
def small_rod(tmp_path):
    d = scene_dict("rod")
    d["particles"]["spacing"] = 0.02
    d["time"] = {"end": 0.2, "outputs": [0.1, 0.2]}
    return write_yaml(tmp_path / "rod.yaml", d)


def test_run_writes_a_result(small_rod, tmp_path, capsys):
    out = tmp_path / "out" / "rod.nc"
    assert main(["run", str(small_rod), "-o", str(out)]) == 0
    with xr.open_dataset(out) as ds:
        assert ds.temperature.shape == (2, ds.sizes["particle"])
    assert "relative L2 error" in capsys.readouterr().err


@pytest.mark.parametrize("problem, field", [
    ({"material": {"thermal_diffusivity": 0.01, "moisture_diffusivity": 1e-6}}, "material.moisture_diffusivity"),
    ({"time": {"end": 0.1, "outputs": [0.2]}}, "time"),
    ({"particles": {"arrangement": "line", "spacing": -1.0}}, "particles.spacing"),
])
def test_bad_input_exits_2_with_one_line_and_no_file(tmp_path, capsys, problem, field):
    d = scene_dict("rod")
    d.update(problem)
    path = write_yaml(tmp_path / "bad.yaml", d)
    out = tmp_path / "bad.nc"
    assert main(["run", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and field in err and "Traceback" not in err
    assert not out.exists()


def test_missing_file_and_bad_yaml_exit_2(tmp_path, capsys):
    assert main(["validate", str(tmp_path / "missing.yaml")]) == 2
    (tmp_path / "broken.yaml").write_text("scene: {\n")
    assert main(["validate", str(tmp_path / "broken.yaml")]) == 2
    assert capsys.readouterr().err.count("\n") == 2


def test_step_above_the_limit_is_refused_with_the_limit(tmp_path, capsys):
    d = scene_dict("rod")
    d["time"]["step"] = 1.0
    path = write_yaml(tmp_path / "fast.yaml", d)
    out = tmp_path / "fast.nc"
    assert main(["run", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "stability limit 0.0015" in err and not out.exists()


def test_validate_and_schema(capsys):
    assert main(["validate", str(SCENES / "cylinder.yaml")]) == 0
    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out.split("\n", 1)[1])
    assert schema["discriminator"]["propertyName"] == "scene"


def test_console_script_is_installed(small_rod, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "soilsph.cli", "validate", str(small_rod)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_version_prints_name_and_version(capsys):
    from soilsph import __version__

    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out == f"soilsph {__version__}\n"


def test_help_is_plain_text(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    assert "``" not in out and "--version" in out
