"""A sweep gathered and tabled: the columns a heat-only scene has, counts as integers."""

import pytest
import yaml

from soilsph.workflow import sweeps as atlas

from conftest import scene_dict

SWEEP = {"name": "rod", "base": "rod", "fixed": {"time.end": 0.5, "time.outputs": [0.1, 0.5]},  # 5,000 steps
         "vary": {"spacing_ratio": [10, 25], "operator": ["brookshaw", "corrected"]}}


@pytest.fixture(scope="module")
def rod_sweep(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    scene = tmp / "rod.yaml"
    scene.write_text(yaml.safe_dump(scene_dict("rod")))
    runs = [tmp / f"{k}.nc" for k in range(4)]
    for point, path in zip(atlas.points(SWEEP), runs):
        atlas.run_point(scene, SWEEP, point, path)
    return atlas.gather(runs, SWEEP)


def test_a_heat_only_sweep_gathers_no_moisture(rod_sweep):
    assert not [v for v in rod_sweep.data_vars if v.startswith("moisture")]
    assert "comment" in rod_sweep.temperature_error_l2.attrs  # the definition travels with it


def test_tables_have_only_columns_with_data_and_integer_counts(rod_sweep):
    csv, md = atlas.table(rod_sweep)
    header = md.splitlines()[2]
    assert "moisture" not in header and "nan" not in md and "moisture" not in csv.splitlines()[0]
    assert "e+" not in md and "e+" not in csv  # counts are never in exponent notation
    cols = [c.strip() for c in header.strip("|").split("|")]
    row = dict(zip(cols, (c.strip() for c in md.splitlines()[4].strip("|").split("|"))))
    steps = int(rod_sweep.steps.isel(spacing_ratio=0, operator=0))
    assert steps == 5000 and row["steps"] == "5,000"
    csv_row = dict(zip(csv.splitlines()[0].split(","), csv.splitlines()[1].split(",")))
    assert csv_row["steps"] == str(steps)  # plain for programs
    assert md.startswith("Errors at t = 0.5 s (|x| <= 1 m)")


def test_the_cylinders_time_reads_in_days(rod_sweep):
    ds = rod_sweep.assign_coords(time=[86400.0, 432000.0])
    assert atlas.table(ds)[1].startswith("Errors at t = 5 d ")
