import json
import shutil
import subprocess
import sys

import pytest
import xarray as xr
import yaml

from soilsph.cli import main

from conftest import ROOT, SCENES, scene_dict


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


ROD_TEXT = (SCENES / "rod.yaml").read_text()


def rod_with(**sections):
    d = scene_dict("rod")
    for section, values in sections.items():
        d[section] = {**d[section], **values}
    return d


BOMB = "[&a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1], " + ", ".join(
    f"&{c} [{', '.join([f'*{p}'] * 10)}]" for p, c in zip("abcd", "bcde")) + "]"

# One entry per class of bad input: the file (text, bytes, or a scenario mapping), the
# extra arguments, and what the one line must name.
BAD_INPUTS = {
    # encoding
    "binary file": (bytes(range(256)) * 4, [], "not text"),
    "utf-16 file": (ROD_TEXT.encode("utf-16"), [], "UTF-16"),
    "latin-1 file": (("# Température\n" + ROD_TEXT).encode("latin-1"), [], "not UTF-8"),
    # structure
    "empty file": ("", [], "empty"),
    "a list": ("- 1\n", [], "holds a list"),
    "broken YAML": ("scene: {\n", [], "not valid YAML at line 1"),
    # YAML features
    "duplicate key": (ROD_TEXT + "scene: rod\n", [], "scene: duplicate key at line 26"),
    "alias bomb": ("scene: rod\nx: " + BOMB + "\n", [], "the value at line 2 holds more than 100,000 values"),
    "python tag": (ROD_TEXT.replace("strength: 5.0", "strength: !!python/object/apply:os.system [ls]"), [],
                   "could not determine a constructor"),
    # numeric type
    "boolean": (rod_with(source={"strength": True}), [], "source.strength: Input should be a valid number (got true)"),
    "separated digits": (rod_with(source={"strength": "1_000"}), [], "source.strength"),
    "decimal comma": (rod_with(source={"strength": "1,5"}), [], "source.strength"),
    # numeric range
    "huge temperature": (rod_with(initial={"temperature": 1e308}), [], "initial.temperature: must be at most 10000"),
    "huge diffusivity": (rod_with(material={"thermal_diffusivity": 1e308}), [], "material.thermal_diffusivity"),
    "subnormal spacing": (rod_with(particles={"spacing": 1e-320}), [], "particles.spacing: must be at least 1e-06"),
    "end at the float max": (rod_with(time={"end": 1e308}), [], "time.end"),
    "negative spacing": (rod_with(particles={"spacing": -1.0}), [], "particles.spacing"),
    # cross-field
    "moisture key on a rod": (rod_with(material={"moisture_diffusivity": 1e-6}), [], "material.moisture_diffusivity"),
    "output after end": (rod_with(time={"end": 0.1, "outputs": [0.2], "step": None}), [], "time.outputs: output time"),
    "step for krylov": (rod_with(time={"integrator": "krylov"}), [], "time.step: krylov"),
    "too many steps": (rod_with(time={"step": 1e-9}), [], "time.step: time.end / time.step"),
    "step above the stability limit": (rod_with(time={"step": 1.0}), [], "time.step: 1 s exceeds the explicit Euler "
                                                                          "stability limit 0.001504 s"),
    # overrides
    "malformed override": (ROD_TEXT, ["--set", "time.end=["], "override 'time.end=[': not valid YAML"),
    "override without a value": (ROD_TEXT, ["--set", "time.end"], "expected section.key=value"),
    "override alias bomb": (ROD_TEXT, ["--set", f"time.outputs={BOMB}"], "holds more than 100,000 values"),
    "override as text": (ROD_TEXT, ["--set", "time.end='1.5'"], "time.end: Input should be a valid number"),
    "override out of range": (ROD_TEXT, ["--set", "time.step=1e-320"], "time.step: must be at least 1e-09"),
}


def write_input(path, content):
    if isinstance(content, dict):
        return write_yaml(path, content)
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return path


@pytest.mark.parametrize("command", ["run", "validate"])
@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_input_exits_2_with_one_line_naming_the_field_and_no_file(tmp_path, capsys, case, command):
    content, extra, phrase = BAD_INPUTS[case]
    path = write_input(tmp_path / "bad.yaml", content)
    out = tmp_path / "bad.nc"
    assert main([command, str(path), *extra, *(["-o", str(out)] if command == "run" else [])]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"soilsph: {path}: ") and "Traceback" not in err
    assert phrase in err
    assert not any(tmp_path.glob("*.nc"))


@pytest.mark.parametrize("case", ["binary file", "alias bomb", "huge temperature", "step above the stability limit"])
def test_bad_input_in_a_real_process_ends_without_a_traceback(tmp_path, case):
    content, extra, phrase = BAD_INPUTS[case]
    path = write_input(tmp_path / "bad.yaml", content)
    out = tmp_path / "bad.nc"
    proc = subprocess.run([sys.executable, "-m", "soilsph.cli", "run", str(path), *extra, "-o", str(out), "-q"],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and phrase in proc.stderr, proc.stderr
    assert not out.exists()


def test_a_directory_exits_2(tmp_path, capsys):
    assert main(["validate", str(tmp_path)]) == 2
    assert "cannot read the file" in capsys.readouterr().err


def test_validate_states_the_stability_limit(small_rod, capsys):
    assert main(["validate", str(small_rod)]) == 0
    out = capsys.readouterr().out
    assert "201 particles, explicit step limit 0.02407 s, euler step 0.01204 s" in out


def test_missing_file_and_bad_yaml_exit_2(tmp_path, capsys):
    assert main(["validate", str(tmp_path / "missing.yaml")]) == 2
    (tmp_path / "broken.yaml").write_text("scene: {\n")
    assert main(["validate", str(tmp_path / "broken.yaml")]) == 2
    assert capsys.readouterr().err.count("\n") == 2


@pytest.fixture
def config_copy(tmp_path):
    shutil.copytree(ROOT / "config", tmp_path / "config")
    return tmp_path / "config" / "config.yaml"


@pytest.mark.parametrize("edit, args, phrase", [
    (None, ["rod", "spacing_ratio~3/rule~centre/operator~corrected"], "sweep point 'spacing_ratio~3/"),
    (None, ["sphere", "x~1"], "sweep 'sphere' is not one of ['cylinder', 'rod']"),
    ("atlas: full\n", ["rod", "x~1"], "atlas: duplicate key at line"),
    ("stray: 1\n", ["rod", "x~1"], "stray: Extra inputs"),
])
def test_bad_sweep_input_exits_2_with_one_line(config_copy, tmp_path, capsys, edit, args, phrase):
    if edit:
        config_copy.write_text(config_copy.read_text() + edit)
    out = tmp_path / "point.nc"
    assert main(["sweep-run", str(config_copy), *args, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and phrase in err and not out.exists()


def test_config_numbers_read_alike_by_snakemake_and_the_package(config_copy):
    """Snakemake reads the config as YAML 1.1 (1e-4 is text there), the package as YAML
    1.2; both must name a sweep's points alike."""
    from soilsph.workflow.sweeps import point_name, points
    from soilsph.workflow.config import load_config, validate_config

    text = config_copy.read_text().replace("spacing_ratio: [25, 50, 100, 200]", "spacing_ratio: [25, 5e1]")
    config_copy.write_text(text)
    by_snakemake = validate_config(yaml.safe_load(text), config_copy.parent.parent).sweep("rod").model_dump()
    by_package = load_config(config_copy).sweep("rod").model_dump()
    assert [point_name(p) for p in points(by_snakemake)] == [point_name(p) for p in points(by_package)]
    assert by_package["vary"]["spacing_ratio"] == [25, 50.0]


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
