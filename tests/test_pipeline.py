"""The Snakemake pipeline end to end, on a reduced config: every figure and dataset is
produced and opens; a second run does nothing; editing one scene reruns only its part.

About a minute of Snakemake jobs, so deselected by default; run with
`python -m pytest -q -m pipeline` (CI does, as a step of its own)."""

import pytest
import xarray as xr

from conftest import snakemake

pytestmark = pytest.mark.pipeline

FIGURES = ["fig02_rectangular", "fig03_staggered", "fig04_annular", "fig05_rod",
           "fig07_temperature_profiles", "fig08_moisture_profiles", "fig09_temperature_histories",
           "fig10_moisture_histories", "atlas_cylinder_work_precision", "atlas_cylinder_convergence",
           "atlas_rod_work_precision", "atlas_rod_convergence", "atlas_cylinder_error_profiles",
           "atlas_buried_work_precision", "atlas_buried_convergence", "buried_maps", "buried_sources",
           "drying_maps", "drying_sources", "atlas_load_response"]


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
