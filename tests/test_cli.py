import json
import os
import shutil
import signal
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


def test_no_exact_writes_no_exact_solution_and_no_error_and_says_so(small_rod, tmp_path, capsys):
    paths = {flag: tmp_path / f"{flag or 'exact'}.nc" for flag in ("", "--no-exact")}
    for flag, out in paths.items():
        assert main(["run", str(small_rod), "-o", str(out), *([flag] if flag else [])]) == 0
        said = capsys.readouterr().err
        assert ("no exact solution (--no-exact), so no error" in said) == bool(flag)
    with xr.open_dataset(paths[""]) as full, xr.open_dataset(paths["--no-exact"]) as bare:
        assert {"temperature_exact", "temperature_error_l2", "temperature_error_max"} <= set(full.data_vars)
        assert full.attrs["exact_wall_time"] > 0 and "exact_wall_time" in full.attrs["attribute_units"]
        assert set(bare.data_vars) == set(full.data_vars) - {"temperature_exact", "temperature_error_l2",
                                                             "temperature_error_max"}
        assert "exact_wall_time" not in bare.attrs
        assert (bare.temperature.values == full.temperature.values).all()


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
    assert "estimate: 201 particles" in out and "explicit step limit 0.02407 s, euler step 0.01204 s" in out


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
    (None, ["sphere", "x~1"], "sweep 'sphere' is not one of ['backfill', 'buried', 'cylinder', 'load', 'rod']"),
    ("atlas: full\n", ["rod", "x~1"], "atlas: duplicate key at line"),
    ("stray: 1\n", ["rod", "x~1"], "stray: Extra inputs"),
    (("[25, 50, 100, 200]", "[25, 0.5]"), ["rod", "spacing_ratio~0.5/rule~centre/operator~corrected"],
     "rod.yaml at spacing_ratio~0.5/rule~centre/operator~corrected: particles.spacing: the source"),
])
def test_bad_sweep_input_exits_2_with_one_line(config_copy, tmp_path, capsys, edit, args, phrase):
    if isinstance(edit, tuple):
        config_copy.write_text(config_copy.read_text().replace(*edit))
    elif edit:
        config_copy.write_text(config_copy.read_text() + edit)
    out = tmp_path / "point.json"
    assert main(["sweep-point", str(config_copy), *args, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and phrase in err and not out.exists()


@pytest.fixture
def rod_point(tmp_path):
    """A point file of the repository's rod sweep (not run here)."""
    from soilsph.workflow.config import load_config

    from soilsph.workflow.sweeps import write_point

    return write_point(load_config(CONFIG).sweep_point("rod", ROD_POINT), tmp_path / "point.json")


@pytest.mark.parametrize("case", ["not JSON", "binary", "invalid scenario", "unknown parameter", "no scenario"])
def test_a_bad_point_file_exits_2_with_one_line_and_no_result(rod_point, tmp_path, capsys, case):
    from test_sweeps import write_bad_point

    from soilsph.workflow.sweeps import read_point

    path, phrase = write_bad_point(tmp_path / "bad.json", [read_point(rod_point)], case)
    out = tmp_path / "result.nc"
    assert main(["sweep-run", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"soilsph: {path}: ") and phrase in err and not out.exists()
    assert main(["sweep-run", str(tmp_path / "missing.json"), "-o", str(out)]) == 2
    assert "missing.json: cannot read the file (No such file or directory)" in capsys.readouterr().err


def test_a_point_goes_from_the_config_to_its_file_its_run_and_the_table(config_copy, tmp_path, capsys):
    cfg = yaml.safe_load(config_copy.read_text())
    cfg["sweep_sets"]["small"]["rod"] = {"base": "rod", "fixed": {"time.end": 0.2, "time.outputs": [0.2]}, "vary": {
        "spacing_ratio": [10, 20.0], "rule": ["volume_fraction", "centre"], "operator": ["brookshaw", "corrected"]}}
    write_yaml(config_copy, cfg)
    from soilsph.workflow.config import load_config
    from soilsph.workflow.sweeps import read_point

    cfg = load_config(config_copy)
    names = [p.name for p in cfg.sweep_points("rod")][::7]  # the first and the last
    points, results = [], []
    for name in names:
        points.append(tmp_path / name / "point.json")
        results.append(tmp_path / name / "result.nc")
        assert main(["sweep-point", str(config_copy), "rod", name, "-o", str(points[-1])]) == 0
        assert read_point(points[-1]) == cfg.sweep_point("rod", name)
        assert main(["sweep-run", str(points[-1]), "-o", str(results[-1]), "--threads", "1"]) == 0
    tables = [str(tmp_path / f"rod.{ext}") for ext in ("nc", "csv", "md")]
    assert main(["sweep-gather", str(config_copy), "rod", "--points", *map(str, points), "--results",
                 *map(str, results), "--nc", tables[0], "--csv", tables[1], "--md", tables[2]]) == 0
    assert capsys.readouterr().err == ""
    with xr.open_dataset(tables[0]) as ds:
        assert list(ds.spacing_ratio.values) == [10, 20] and ds.steps.notnull().sum() == 2
    header, *rows = [line.split(",") for line in (tmp_path / "rod.csv").read_text().splitlines()]
    rows = [dict(zip(header, row)) for row in rows]
    assert [(float(r["spacing_ratio"]), r["rule"], r["operator"]) for r in rows] == [
        (10, "volume_fraction", "brookshaw"), (20, "centre", "corrected")]
    assert main(["sweep-gather", str(config_copy), "rod", "--points", str(points[0]), "--results",
                 str(results[1]), "--nc", tables[0], "--csv", tables[1], "--md", tables[2]]) == 2
    assert f"{results[1]}: not the run of the point {names[0]!r}" in capsys.readouterr().err


def test_a_point_run_with_no_exact_has_no_errors(config_copy, tmp_path):
    cfg = yaml.safe_load(config_copy.read_text())
    cfg["sweep_sets"]["small"]["rod"] = {"base": "rod", "fixed": {"time.end": 0.2, "time.outputs": [0.2]}, "vary": {
        "spacing_ratio": [10]}}
    write_yaml(config_copy, cfg)
    point, result = tmp_path / "point.json", tmp_path / "result.nc"
    assert main(["sweep-point", str(config_copy), "rod", "spacing_ratio~10", "-o", str(point)]) == 0
    assert main(["sweep-run", str(point), "-o", str(result), "--no-exact"]) == 0
    with xr.open_dataset(result) as ds:
        assert "temperature" in ds and not any("exact" in v or "error" in v for v in ds.data_vars)
        assert ds.attrs["sweep_point"] == "spacing_ratio~10"


def test_config_numbers_read_alike_by_snakemake_and_the_package(config_copy):
    """Snakemake reads the config as YAML 1.1 (1e-4 is text there), the package as YAML
    1.2; both must name a sweep's points alike."""
    from soilsph.workflow.sweeps import point_name, points
    from soilsph.workflow.config import load_config, validate_config

    text = config_copy.read_text().replace("spacing_ratio: [25, 50, 100, 200]", "spacing_ratio: [25, 5e1]")
    config_copy.write_text(text)
    by_snakemake = validate_config(yaml.safe_load(text), config_copy.parent.parent).sweep("rod")
    by_package = load_config(config_copy).sweep("rod")
    assert [point_name(p) for p in points(by_snakemake)] == [point_name(p) for p in points(by_package)]
    assert by_package.vary["spacing_ratio"] == [25, 50.0]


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


# -- refused before the work ---------------------------------------------------------------

CONFIG = SCENES.parent / "config.yaml"
ROD_POINT = "spacing_ratio~25/rule~volume_fraction/operator~brookshaw"


def commands(tmp_path, scenario, result):
    """Every output option, and a command line with OUT where that output goes."""
    gather = ["sweep-gather", str(CONFIG), "rod", "--points", str(tmp_path / "point.json"), "--results", str(result)]
    return {
        "run -o": ["run", str(scenario), "-o", "OUT"],
        "particles -o": ["particles", str(scenario), "-o", "OUT"],
        "sweep-point -o": ["sweep-point", str(CONFIG), "rod", ROD_POINT, "-o", "OUT"],
        "sweep-run -o": ["sweep-run", str(tmp_path / "point.json"), "-o", "OUT"],
        "sweep-gather --nc": gather + ["--nc", "OUT", "--csv", str(tmp_path / "t.csv"), "--md", str(tmp_path / "t.md")],
        "sweep-gather --csv": gather + ["--nc", str(tmp_path / "t.nc"), "--csv", "OUT", "--md", str(tmp_path / "t.md")],
        "sweep-gather --md": gather + ["--nc", str(tmp_path / "t.nc"), "--csv", str(tmp_path / "t.csv"), "--md", "OUT"],
        "figure -o": ["figure", "fig05", str(result), "-o", "OUT"],
    }


# Each: the output path from (tmp_path, the command's own input file), and the reason's words.
BAD_OUTPUTS = {
    "existing-directory": (lambda tmp, own: str(tmp), "it is a directory"),
    "unwritable-directory": (lambda tmp, own: "/sys/soilsph-test.nc", "no file can be created in /sys"),
    "its-own-input": (lambda tmp, own: str(own), "it is also an input"),
    "dev-null": (lambda tmp, own: os.devnull, "not a regular file"),
    "empty": (lambda tmp, own: "", "the path is empty"),
    "name-too-long": (lambda tmp, own: str(tmp / ("r" * 240 + ".nc")), "more than the 255 bytes"),
    "under-a-file": (lambda tmp, own: str(tmp / "rod.yaml" / "out.nc"), "is not a directory"),
}


@pytest.fixture
def result_file(tmp_path):
    path = tmp_path / "result.nc"
    path.write_bytes(b"not read: the output is refused first")
    return path


@pytest.fixture
def no_command_runs(monkeypatch):
    import soilsph.cli as cli

    def refuse(args):
        raise AssertionError("the command ran")

    for name in ("_run", "_particles", "_sweep_point", "_sweep_run", "_sweep_gather", "_figure"):
        monkeypatch.setattr(cli, name, refuse)


@pytest.mark.parametrize("case", BAD_OUTPUTS)
@pytest.mark.parametrize("option", ["run -o", "particles -o", "sweep-point -o", "sweep-run -o", "sweep-gather --nc",
                                    "sweep-gather --csv", "sweep-gather --md", "figure -o"])
def test_an_output_that_cannot_be_written_is_refused_before_the_command(
        option, case, small_rod, rod_point, result_file, tmp_path, capsys, no_command_runs):
    make, reason = BAD_OUTPUTS[case]
    own = {"sweep-point -o": CONFIG, "sweep-run -o": rod_point, "sweep-gather --nc": result_file,
           "sweep-gather --csv": result_file, "sweep-gather --md": result_file,
           "figure -o": result_file}.get(option, small_rod)
    out = make(tmp_path, own)
    argv = [out if a == "OUT" else a for a in commands(tmp_path, small_rod, result_file)[option]]
    before = sorted(os.listdir(tmp_path))
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"soilsph: cannot write {out or repr(out)}: ") and reason in err
    assert sorted(os.listdir(tmp_path)) == before


def test_two_outputs_of_one_command_may_not_be_one_file(tmp_path, result_file, capsys, no_command_runs):
    same = str(tmp_path / "t.nc")
    assert main(["sweep-gather", str(CONFIG), "rod", "--points", str(tmp_path / "point.json"), "--results",
                 str(result_file), "--nc", same, "--csv", same, "--md", str(tmp_path / "t.md")]) == 2
    assert "it is named twice" in capsys.readouterr().err


def test_missing_directories_are_created_for_every_output(small_rod, tmp_path):
    out = tmp_path / "a" / "b" / "rod.nc"
    assert main(["particles", str(small_rod), "-o", str(out)]) == 0
    assert os.listdir(out.parent) == ["rod.nc"]


HEAVY = ["numba", "xarray", "matplotlib", "scipy"]
PROBE = """
import sys
from soilsph.cli import main
status = main(sys.argv[1:])
print(status, *[m for m in %r if m in sys.modules])
""" % HEAVY


def huge(tmp_path, spacing=2e-4, **time):
    """The cylinder at 2e-4 m (2e9 particles: finer is refused while reading), or another spacing."""
    d = scene_dict("cylinder")
    d["particles"]["spacing"] = spacing
    d["time"].update(time)
    return write_yaml(tmp_path / "huge.yaml", d)


@pytest.mark.parametrize("argv", [
    pytest.param(lambda tmp, rod: ["run", str(rod), "-o", "/sys/x.nc"], id="run-unwritable"),
    pytest.param(lambda tmp, rod: ["run", str(rod), "-o", str(tmp)], id="run-directory"),
    pytest.param(lambda tmp, rod: ["figure", "fig05", str(rod), "-o", str(tmp)], id="figure-directory"),
    pytest.param(lambda tmp, rod: ["sweep-run", str(rod), "-o", str(tmp / "x.nc")], id="sweep-run-not-a-point"),
    pytest.param(lambda tmp, rod: ["run", str(huge(tmp)), "-o", str(tmp / "x.nc")], id="run-2e9-particles"),
    pytest.param(lambda tmp, rod: ["particles", str(huge(tmp)), "-o", str(tmp / "x.nc")], id="particles-2e9"),
    pytest.param(lambda tmp, rod: ["run", str(huge(tmp, 0.05, integrator="euler", end=1e12, outputs=[1e12])),
                                   "-o", str(tmp / "x.nc")], id="run-euler-to-1e12-s"),
])
def test_refusals_come_before_numba_xarray_or_any_allocation(argv, tmp_path, small_rod):
    proc = subprocess.run([sys.executable, "-c", PROBE, *argv(tmp_path, small_rod)], capture_output=True, text=True)
    assert proc.stdout.split() == ["2"], proc.stdout  # exit status 2 and no heavy module loaded
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert not (tmp_path / "x.nc").exists()


START_UP = """
import sys
from soilsph.cli import main
try:
    status = main(sys.argv[1:])
except SystemExit as done:  # argparse's --version
    status = done.code
print(status, *[m for m in ("numba", "scipy", "scipy.stats", "xarray", "pandas", "netCDF4", "matplotlib", "pyamg")
                if m in sys.modules])
"""


@pytest.mark.parametrize("argv, loaded", [
    (["--version"], []),
    # validating builds the operator (numba, scipy.sparse), and makes no Dataset, no figure
    (["validate", str(ROOT / "config" / "scenes" / "cylinder.yaml")], ["numba", "scipy"]),
])
def test_a_command_imports_only_what_it_uses(argv, loaded):
    proc = subprocess.run([sys.executable, "-c", START_UP, *argv], capture_output=True, text=True)
    assert proc.stdout.split()[-1 - len(loaded):] == ["0", *loaded], proc.stdout + proc.stderr


def test_a_run_too_large_says_what_it_needs_and_allow_large_lets_it_go(small_rod, tmp_path, capsys, monkeypatch):
    from soilsph import budget

    out = tmp_path / "rod.nc"
    monkeypatch.setattr(budget, "LONGEST_RUN", 1e-9)
    assert main(["run", str(small_rod), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(small_rod) in err and "--allow-large" in err and not out.exists()
    for part in ("particles", "at the peak", "steps of", "particle-steps/s", "coarser particles.spacing"):
        assert part in err
    assert main(["run", str(small_rod), "-o", str(out), "--allow-large", "-q"]) == 0 and out.exists()


def test_validate_prints_the_estimate_and_whether_run_would_refuse(tmp_path, capsys):
    assert main(["validate", str(SCENES / "cylinder.yaml")]) == 0
    out = capsys.readouterr().out
    assert "valid cylinder scenario; estimate: 31,416 particles" in out and "refuse" not in out
    assert main(["validate", str(huge(tmp_path))]) == 0
    assert "run would refuse it without --allow-large: it needs about" in capsys.readouterr().out


def test_a_failed_write_is_one_line_exit_3_and_keeps_the_old_file(small_rod, tmp_path, capsys, monkeypatch):
    out = tmp_path / "rod.nc"
    out.write_text("old")

    def hdf_error(*args, **kwargs):
        raise RuntimeError("NetCDF: HDF error")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", hdf_error)
    assert main(["run", str(small_rod), "-o", str(out), "-q"]) == 3
    err = capsys.readouterr().err
    assert err == f"soilsph: cannot write {out}: NetCDF: HDF error; the existing file is unchanged\n"
    assert out.read_text() == "old" and sorted(os.listdir(tmp_path)) == ["rod.nc", "rod.yaml"]


# -- signals ---------------------------------------------------------------------------------

def long_rod(tmp_path):
    d = scene_dict("rod")
    d["particles"]["spacing"] = 0.0005
    d["time"] = {"end": 1.5, "outputs": [1.5], "step": 1e-6}  # minutes of explicit steps
    return write_yaml(tmp_path / "long.yaml", d)


@pytest.mark.parametrize("signame, after", [
    ("SIGINT", "argparse"), ("SIGINT", "pydantic"), ("SIGINT", "xarray"), ("SIGINT", "numba"),
    ("SIGINT", "soilsph.run"), ("SIGTERM", "pydantic"), ("SIGTERM", "soilsph.run"),
])
def test_a_stop_signal_at_any_moment_is_one_line_and_leaves_nothing(tmp_path, signame, after):
    """Sent as soon as the child has imported ``after`` (told by -X importtime): from
    argparse, the first import of ``main``, on through the imports, numba's set-up and
    the solve.  (Before ``main``, in the interpreter's own start-up, Python answers.)"""
    out = tmp_path / "out" / "long.nc"
    proc = subprocess.Popen([sys.executable, "-X", "importtime", "-m", "soilsph.cli", "run", str(long_rod(tmp_path)),
                             "-o", str(out), "-q"], stderr=subprocess.PIPE, text=True)
    lines = []
    for line in proc.stderr:
        lines.append(line)
        if line.startswith("import time:") and line.rsplit("|", 1)[-1].strip() == after:
            break
    else:
        pytest.fail(f"{after} was not imported: {lines[-3:]}")
    proc.send_signal(getattr(signal, signame))
    lines += proc.stderr.readlines()
    proc.wait()
    said = [line for line in lines if not line.startswith("import time:")]
    assert proc.returncode == 128 + getattr(signal, signame), said
    assert len(said) == 1 and signame in said[0] and "no partial output left" in said[0]
    assert not out.parent.exists() or os.listdir(out.parent) == []


def test_a_signal_the_caller_ignores_stays_ignored():
    """`nohup soilsph run ...` and a script's `soilsph run ... &` hand soilsph SIGHUP or
    SIGINT ignored; catching it anyway would stop a run its user meant to keep going."""
    from soilsph.cli import _catch_stop_signals
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        restore = _catch_stop_signals()
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL  # caught
        restore()
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    finally:
        signal.signal(signal.SIGHUP, previous)


def test_schema_into_a_closed_pipe_exits_quietly():
    proc = subprocess.Popen([sys.executable, "-m", "soilsph.cli", "schema"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before the first line is written
    err = proc.stderr.read()
    assert proc.wait() == 128 + signal.SIGPIPE and err == b""


def test_schema_piped_into_head_prints_no_error():
    proc = subprocess.run(f"{sys.executable} -m soilsph.cli schema | head -1", shell=True, capture_output=True,
                          text=True)
    assert proc.stdout == "{\n" and proc.stderr == ""


def test_a_figure_is_written_where_asked_with_its_pdf_and_nothing_else(small_rod, tmp_path):
    result = tmp_path / "rod.nc"
    assert main(["run", str(small_rod), "-o", str(result), "-q"]) == 0
    out = tmp_path / "figures" / "fig05"  # no suffix: matplotlib's default format, PNG
    assert main(["figure", "fig05", str(result), "-o", str(out)]) == 0
    assert sorted(os.listdir(out.parent)) == ["fig05", "fig05.pdf"]
    assert out.read_bytes().startswith(b"\x89PNG")


@pytest.mark.parametrize("name, inputs, phrase", [
    ("fig99", ["rod.nc"], "no figure named 'fig99'; the figures are fig02"),
    ("fig05", ["rod.nc", "rod.nc"], "takes 1 file (run_nc), got 2"),
    ("fig05", ["missing.nc"], "missing.nc: cannot read it as a NetCDF result (No such file or directory)"),
    ("fig05", ["rod.yaml"], "rod.yaml: cannot read it as a NetCDF result (NetCDF: Unknown file format)"),
    ("fig07", ["rod.nc"], "rod.nc is a rod run; this figure reads a cylinder run"),
    ("fig02", ["rod.nc"], "rod.nc is a rod run; this figure reads a cylinder particle file"),
    ("convergence", ["rod.nc"], "rod.nc is a rod run; this figure reads a gathered atlas"),
    ("buried_maps", ["plain.nc"], "plain.nc is no soilsph result; this figure reads a buried run"),
])
def test_a_figure_of_the_wrong_files_exits_2_with_one_line_and_draws_nothing(small_rod, tmp_path, capsys, name,
                                                                             inputs, phrase):
    assert main(["run", str(small_rod), "-o", str(tmp_path / "rod.nc"), "-q"]) == 0
    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(tmp_path / "plain.nc")
    capsys.readouterr()
    out = tmp_path / "figures" / "f.png"
    assert main(["figure", name, *(str(tmp_path / f) for f in inputs), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and phrase in err, err
    assert not out.parent.exists()
