"""Sweep points as typed values (made once from the config, carried in a JSON point file,
read back whole) and a sweep gathered and tabled: the columns a heat-only scene has,
counts as integers."""

import json
import re

import pytest
import yaml

from soilsph.io import read
from soilsph.scenario import ScenarioError, load_scenario
from soilsph.workflow import sweeps as atlas
from soilsph.workflow.config import Sweep, load_config

from conftest import ROOT, scene_dict

SWEEP = Sweep(fixed={"time.end": 0.5, "time.outputs": [0.1, 0.5]},  # 5,000 steps
              vary={"spacing_ratio": [10, 25], "operator": ["brookshaw", "corrected"]}, base="rod")


@pytest.fixture(scope="module")
def rod_scene(tmp_path_factory):
    scene = tmp_path_factory.mktemp("scene") / "rod.yaml"
    scene.write_text(yaml.safe_dump(scene_dict("rod")))
    return scene


@pytest.fixture(scope="module")
def rod_points(rod_scene):
    return atlas.sweep_points("rod", SWEEP, rod_scene)


@pytest.fixture(scope="module")
def rod_runs(rod_points, tmp_path_factory):
    """Each point written to its file, read back, run; the results in the points' order."""
    tmp = tmp_path_factory.mktemp("sweep")
    points, runs = [], []
    for k, point in enumerate(rod_points):
        points.append(atlas.read_point(atlas.write_point(point, tmp / f"{k}" / "point.json")))
        runs.append(tmp / f"{k}" / "result.nc")
        atlas.run_point(points[-1], runs[-1])
    return points, runs


@pytest.fixture(scope="module")
def rod_sweep(rod_runs):
    return atlas.gather("rod", SWEEP, *rod_runs)


# -- the typed point ---------------------------------------------------------------------

def test_a_point_holds_its_typed_values_and_the_complete_scenario(rod_points, rod_scene):
    assert [p.name for p in rod_points] == [f"spacing_ratio~{r}/operator~{o}" for r in (10, 25)
                                            for o in ("brookshaw", "corrected")]
    point = rod_points[3]
    assert point.sweep == "rod" and point.values == {"spacing_ratio": 25, "operator": "corrected"}
    base = load_scenario(rod_scene)
    sc = point.scenario
    assert sc.particles.spacing == base.source.half_width / 25 and sc.particles.operator == "corrected"
    assert sc.time.end == 0.5 and sc.time.outputs == [0.1, 0.5]  # the fixed values
    assert sc.model_copy(update={"particles": base.particles, "time": base.time}) == base  # nothing else moved


def test_the_point_file_round_trips_to_the_same_point(rod_points, tmp_path):
    point = rod_points[1]
    path = atlas.write_point(point, tmp_path / "deep" / "point.json")
    stored = json.loads(path.read_text())
    assert sorted(stored) == ["scenario", "sweep", "values"]
    assert stored["values"] == {"spacing_ratio": 10, "operator": "corrected"}
    back = atlas.read_point(path)
    assert back == point and back.scenario.to_json() == point.scenario.to_json()
    assert type(back.values["spacing_ratio"]) is int  # 10, not 10.0: the value names the path


def test_a_float_value_stays_a_float(rod_scene, tmp_path):
    sweep = Sweep(base="rod", vary={"spacing_ratio": [25.0], "step": ["auto", 1e-4]})
    points = atlas.sweep_points("rod", sweep, rod_scene)
    back = [atlas.read_point(atlas.write_point(p, tmp_path / f"{k}.json")) for k, p in enumerate(points)]
    assert [p.name for p in back] == ["spacing_ratio~25.0/step~auto", "spacing_ratio~25.0/step~0.0001"]
    assert type(back[0].values["spacing_ratio"]) is float
    assert back[0].scenario.time.step is None and back[1].scenario.time.step == 1e-4


def test_the_config_enumerates_the_points_that_a_path_names():
    cfg = load_config(ROOT / "config" / "config.yaml")
    points = cfg.sweep_points("cylinder")
    assert len(points) == 4 * 3 * 2 * 2
    chosen = points[17]
    found = cfg.sweep_point("cylinder", chosen.name)
    assert found == chosen and found.scenario.particles.spacing == 0.5 / chosen.values["spacing_ratio"]
    assert found.scenario.domain.radius == 3.0 and found.scenario.time.integrator == "krylov"
    with pytest.raises(ScenarioError, match="is not one of the sweep's points, e.g. 'spacing_ratio~5/"):
        cfg.sweep_point("cylinder", "spacing_ratio~6/arrangement~annular/rule~centre/operator~brookshaw")


def test_load_scales_every_source_its_schedule_kept(tmp_path):
    """``load`` multiplies each source's strength (a schedule's every piece) and power,
    after the fixed values; the shipped load sweep's points are the shipped cables at
    those factors, a refusal names its point."""
    cfg = load_config(ROOT / "config" / "config.yaml")
    for point in cfg.sweep_points("load"):
        for s in point.scenario.sources:
            assert s.schedule.strengths[0] == pytest.approx(2.0e-3 * point.values["load"], rel=1e-15)
    scene = tmp_path / "buried.yaml"
    scene.write_text(yaml.safe_dump(scene_dict("buried")))
    base = load_scenario(scene)
    (point,) = atlas.sweep_points("buried", Sweep(base="buried", vary={"load": [1.5]}), scene)
    for given, scaled in zip(base.sources, point.scenario.sources):
        assert scaled.schedule.starts == given.schedule.starts and scaled.schedule.period == given.schedule.period
        assert scaled.schedule.strengths == pytest.approx([1.5 * q for q in given.schedule.strengths], rel=1e-15)
    with pytest.raises(ValueError, match=r"load: each value must be a positive number \(got \[-1\]\)"):
        Sweep(base="buried", vary={"load": [-1]})


def test_a_nonlinear_sweep_gathers_in_the_process_that_ran_it(tmp_path):
    """A run caches its exact solution's transform on its scenario; the gather still knows
    the point it ran (fields compared, not that cache)."""
    scene = tmp_path / "buried.yaml"
    scene.write_text(yaml.safe_dump(scene_dict("buried")))
    two_zone = {"two_zone": {"moist": 1.0, "dry": 0.4, "critical_rise": 15.0, "transition": 10.0}}
    sweep = Sweep(base="buried", fixed={"time": {"integrator": "steady"}, "materials": {}, "regions": [],
                                        "material": {"conductivity": two_zone, "heat_capacity": 2.0e6},
                                        "initial": {"temperature": 15.0}, "particles.spacing": 0.05,
                                        **{f"sources.{k}.strength": 2.0e-3 for k in range(3)}},
                  vary={"load": [0.5, 1.0]})
    points = atlas.sweep_points("buried", sweep, scene)
    runs = [tmp_path / f"{k}.nc" for k in range(len(points))]
    for point, run in zip(points, runs):
        atlas.run_point(point, run)
    ds = atlas.gather("buried", sweep, points, runs)
    hottest = ds.hottest_source_temperature.isel(time=-1).values
    assert hottest[1] - 15.0 > 2 * (hottest[0] - 15.0)  # the soil dried beyond the critical rise: more than linear


def test_a_point_that_makes_a_bad_scenario_is_refused_naming_the_point(rod_scene):
    sweep = Sweep(base="rod", vary={"spacing_ratio": [25, 0.5]})
    with pytest.raises(ScenarioError, match=r"rod.yaml at spacing_ratio~0.5: particles.spacing: the source"):
        atlas.sweep_points("rod", sweep, rod_scene)


@pytest.mark.parametrize("vary, phrase", [
    ({"spacing_ratio": [10, 10.0]}, "spacing_ratio: give each value once"),
    ({"spacing_ratio": [True]}, "spacing_ratio.0: a swept value is a number or text (got true)"),
    ({"step": [None]}, "step.0: a swept value is a number or text (got null)"),
    ({"spin": [1]}, "vary.spin"),
])
def test_a_sweep_with_values_no_point_could_carry_is_refused(tmp_path, vary, phrase):
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    cfg["sweep_sets"]["small"]["rod"]["vary"] = vary
    from soilsph.workflow.config import validate_config

    with pytest.raises(ScenarioError, match=re.escape(phrase)):
        validate_config(cfg, ROOT)


# Each: what the point file holds (text, or a mapping written as JSON), and the reason's words.
BAD_POINT_FILES = {
    "not JSON": ('{"sweep": "rod",', "not valid YAML"),
    "empty": ("", "the file is empty"),
    "a list": ("[1, 2]", "holds a list"),
    "binary": (bytes(range(256)), "not text"),
    "duplicate key": ('{"sweep": "rod", "sweep": "cylinder", "values": {}, "scenario": {}}', "duplicate key"),
    "no scenario": ({"sweep": "rod", "values": {"spacing_ratio": 25}}, "scenario: missing"),
    "invalid scenario": (lambda p: {**p, "scenario": {**p["scenario"], "particles": {
        **p["scenario"]["particles"], "spacing": -1.0}}},
        "scenario.particles.spacing: must be at least 1e-06 (got -1)"),
    "no scene": (lambda p: {**p, "scenario": {"scene": "sphere"}}, "scenario: Input tag 'sphere'"),
    "scenario key typo": (lambda p: {**p, "scenario": {**p["scenario"], "tme": 1}}, "scenario.tme: unknown key"),
    "unknown parameter": (lambda p: {**p, "values": {"spin": 1}}, "values.spin"),
    "value of no type a sweep has": (lambda p: {**p, "values": {"spacing_ratio": [25]}},
                                     "values.spacing_ratio: a swept value is a number or text (got [25])"),
    "no values": (lambda p: {**p, "values": {}}, "values: Dictionary should have at least 1 item"),
    "stray key": (lambda p: {**p, "note": 1}, "note: Extra inputs are not permitted"),
    "no sweep": (lambda p: {k: v for k, v in p.items() if k != "sweep"}, "sweep: Field required"),
}


def write_bad_point(path, rod_points, case):
    content, phrase = BAD_POINT_FILES[case]
    if callable(content):
        content = content(json.loads(rod_points[0].to_json()))
    if isinstance(content, dict):
        content = json.dumps(content)
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return path, phrase


@pytest.mark.parametrize("case", BAD_POINT_FILES)
def test_a_bad_point_file_is_refused_with_one_line_naming_it(rod_points, tmp_path, case):
    path, phrase = write_bad_point(tmp_path / "point.json", rod_points, case)
    with pytest.raises(ScenarioError) as info:
        atlas.read_point(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and phrase in message and "\n" not in message


# -- gathered --------------------------------------------------------------------------------

def test_gather_puts_each_run_where_its_point_says(rod_runs, rod_sweep):
    points, runs = rod_runs
    shuffled = atlas.gather("rod", SWEEP, points[::-1], runs[::-1])
    assert shuffled.equals(rod_sweep)
    assert list(rod_sweep.spacing_ratio.values) == [10, 25]
    assert list(rod_sweep.operator.values) == ["brookshaw", "corrected"]
    for point, run in zip(points, runs):
        at, result = rod_sweep.sel(point.values), read(run)
        for name in ("particles", "steps", "solve_wall_time"):
            assert float(at[name]) == result.attrs[name]
        assert (at.temperature_error_l2.values == result.temperature_error_l2.values).all()
    assert set(rod_sweep.particles.values.ravel()) == {81, 201}  # so each spacing has its own row
    assert json.loads(rod_sweep.attrs["sweep"]) == {**SWEEP.model_dump(), "name": "rod"}


def test_gather_leaves_an_absent_point_empty(rod_runs):
    points, runs = rod_runs
    ds = atlas.gather("rod", SWEEP, points[:3], runs[:3])
    assert ds.steps.isnull().sum() == 1 and ds.steps.sel(spacing_ratio=25, operator="corrected").isnull()


@pytest.mark.parametrize("change, phrase", [
    (lambda p, r: (p[:2], r[:1]), "2 point files for 1 result files"),
    (lambda p, r: ([p[0], p[0]], r[:2]), "is given twice"),
    (lambda p, r: ([p[0].model_copy(update={"sweep": "cylinder"})], r[:1]), "belongs to the sweep 'cylinder'"),
    (lambda p, r: ([p[0].model_copy(update={"values": {"spacing_ratio": 50, "operator": "corrected"}})], r[:1]),
     "is not one of the sweep's points"),
    (lambda p, r: (p[:2], r[1::-1]), "not the run of the point 'spacing_ratio~10/operator~brookshaw'"),
])
def test_gather_refuses_points_and_results_that_do_not_belong_together(rod_runs, change, phrase):
    points, results = change(*rod_runs)
    with pytest.raises(ScenarioError, match=phrase):
        atlas.gather("rod", SWEEP, points, results)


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
