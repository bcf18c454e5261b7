"""The Snakemake pipeline end to end, on a reduced config: every figure and dataset is
produced and opens; a second run does nothing; editing one scene reruns only its part."""

import shutil
import subprocess
import sys

import pytest
import xarray as xr
import yaml

from soilsph.scenario import read_yaml

from conftest import ROOT

FIGURES = ["fig02_rectangular", "fig03_staggered", "fig04_annular", "fig05_rod",
           "fig07_temperature_profiles", "fig08_moisture_profiles", "fig09_temperature_histories",
           "fig10_moisture_histories", "atlas_cylinder_work_precision", "atlas_cylinder_convergence",
           "atlas_rod_work_precision", "atlas_rod_convergence", "atlas_cylinder_error_profiles"]


def snakemake(workdir, *args):
    cmd = [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(workdir), "--cores", "2",
           *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def workflow(tmp_path_factory):
    work = tmp_path_factory.mktemp("pipeline")
    shutil.copytree(ROOT / "config", work / "config")
    scenes = work / "config" / "scenes"
    rod = read_yaml(scenes / "rod.yaml")
    rod["particles"]["spacing"] = 0.02
    rod["time"].pop("step")
    (scenes / "rod.yaml").write_text(yaml.safe_dump(rod))
    cyl = read_yaml(scenes / "cylinder.yaml")
    cyl["particles"]["spacing"] = 0.1
    cyl["domain"]["radius"] = 2.0
    (scenes / "cylinder.yaml").write_text(yaml.safe_dump(cyl))
    cfg = read_yaml(work / "config" / "config.yaml")
    small = cfg["sweep_sets"]["small"]
    small["cylinder"]["fixed"]["domain.radius"] = 1.5
    small["cylinder"]["fixed"]["time.outputs"] = [43200.0, 86400.0]
    small["cylinder"]["fixed"]["time.end"] = 86400.0
    small["cylinder"]["vary"] = {"spacing_ratio": [5, 10], "arrangement": ["rectangular", "staggered", "annular"],
                                 "rule": ["volume_fraction"]}
    small["rod"]["vary"] = {"spacing_ratio": [10, 25], "operator": ["brookshaw", "corrected"]}
    small["rod"]["fixed"] = {"time.step": None, "time.end": 0.5, "time.outputs": [0.5]}
    cfg["stability_report"] = False
    (work / "config" / "config.yaml").write_text(yaml.safe_dump(cfg))
    proc = snakemake(work)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return work


def test_every_figure_is_produced(workflow):
    for stem in FIGURES:
        for ext in ("png", "pdf"):
            path = workflow / "results" / "figures" / f"{stem}.{ext}"
            assert path.is_file() and path.stat().st_size > 1000, path
    from matplotlib.image import imread
    assert imread(workflow / "results" / "figures" / "fig05_rod.png").shape[2] in (3, 4)


def test_every_dataset_opens(workflow):
    for name in ("runs/rod.nc", "runs/cylinder.nc", "accuracy/cylinder.nc", "accuracy/rod.nc",
                 "arrangements/annular.nc"):
        with xr.open_dataset(workflow / "results" / name) as ds:
            assert ds.attrs["software_version"]
    with xr.open_dataset(workflow / "results" / "accuracy" / "cylinder.nc") as ds:
        assert set(ds.temperature_error_l2.dims) == {"spacing_ratio", "arrangement", "rule", "time"}
        assert ds.temperature_error_l2.notnull().all()
    assert (workflow / "results" / "accuracy" / "rod.md").read_text().count("\n") >= 6
    assert any((workflow / "results" / "benchmarks").rglob("*.tsv"))


def test_second_run_does_nothing_and_one_scene_edit_reruns_only_its_part(workflow):
    proc = snakemake(workflow, "-n")
    assert "Nothing to be done" in proc.stdout + proc.stderr
    rod = workflow / "config" / "scenes" / "rod.yaml"
    rod.write_text(rod.read_text() + "\n# edited\n")
    proc = snakemake(workflow, "-n", "--quiet", "rules")
    out = proc.stdout + proc.stderr
    assert "run_scene" in out and "figure_rod" in out
    assert "figure_cylinder" not in out and "figure_arrangement" not in out
