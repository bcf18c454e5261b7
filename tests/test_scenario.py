import json
import math

import pytest

from soilsph import ScenarioError, load_scenario, parse_scenario
from soilsph.scenario import json_schema, scenario_from_json

from conftest import SCENES, cylinder, rod, scene_dict


@pytest.mark.parametrize("name", ["rod", "cylinder"])
def test_repository_scenes_validate_and_round_trip_through_json(name):
    sc = load_scenario(SCENES / f"{name}.yaml")
    assert sc.scene == name
    assert scenario_from_json(sc.to_json()) == sc


def test_rod_is_the_papers_verification_run():
    sc = load_scenario(SCENES / "rod.yaml")
    assert (sc.particles.spacing, sc.time.step, sc.particles.kernel, sc.particles.smoothing_ratio) == (
        0.005, 1e-4, "gaussian", 1.0)
    assert sc.time.outputs == [0.1, 0.5, 1.0, 1.5]
    assert (sc.source.half_width, sc.source.strength, sc.material.thermal_diffusivity) == (0.5, 5.0, 0.01)


def test_cylinder_carries_the_papers_section_4_values():
    sc = load_scenario(SCENES / "cylinder.yaml")
    m = sc.material
    assert (m.thermal_diffusivity, m.moisture_diffusivity, m.thermal_moisture_diffusivity) == (1e-6, 1.5e-6, 1e-8)
    assert (sc.source.radius, sc.source.strength, sc.initial.temperature, sc.initial.moisture) == (
        0.5, 2e-4, 20.0, 0.25)


@pytest.mark.parametrize("key", ["moisture_diffusivity", "thermal_moisture_diffusivity"])
def test_rod_rejects_moisture_keys(key):
    d = scene_dict("rod")
    d["material"][key] = 1e-6
    with pytest.raises(ScenarioError, match=rf"material\.{key}: unknown key for a rod scene"):
        parse_scenario(d)


def test_rod_rejects_initial_moisture():
    d = scene_dict("rod")
    d["initial"]["moisture"] = 0.2
    with pytest.raises(ScenarioError, match=r"initial\.moisture"):
        parse_scenario(d)


@pytest.mark.parametrize("section, key, value, reason", [
    ("material", "thermal_diffusivity", 0.0, "greater than 0"),
    ("material", "moisture_diffusivity", -1e-6, "greater than 0"),
    ("material", "thermal_moisture_diffusivity", -1e-9, "greater than or equal to 0"),
    ("material", "thermal_diffusivity", math.inf, "finite"),
    ("material", "thermal_diffusivity", math.nan, "finite"),
    ("initial", "moisture", 1.5, "less than or equal to 1"),
    ("initial", "moisture", -0.1, "greater than or equal to 0"),
    ("particles", "spacing", 0.0, "greater than 0"),
    ("particles", "arrangement", "hexagonal", "rectangular"),
    ("particles", "kernel", "quintic", "gaussian"),
    ("particles", "weight_precision", "float16", "float64"),
    ("domain", "radius", -5.0, "greater than 0"),
    ("source", "strength", -1.0, "greater than or equal to 0"),
])
def test_cylinder_bounds_name_the_field(section, key, value, reason):
    d = scene_dict("cylinder")
    d[section][key] = value
    with pytest.raises(ScenarioError, match=rf"^{section}\.{key}: .*{reason}"):
        parse_scenario(d)


def test_zero_strength_is_allowed():
    assert cylinder(source={"strength": 0.0}).source.strength == 0.0


def test_typo_fails_loudly():
    d = scene_dict("cylinder")
    d["particles"]["spaceing"] = 0.05
    with pytest.raises(ScenarioError, match=r"particles\.spaceing: unknown key"):
        parse_scenario(d)


def test_unknown_scene():
    d = scene_dict("cylinder")
    d["scene"] = "sphere"
    with pytest.raises(ScenarioError, match="scene"):
        parse_scenario(d)


def test_source_must_lie_inside_the_domain():
    with pytest.raises(ScenarioError, match="smaller than domain.radius"):
        cylinder(domain={"radius": 0.4})
    with pytest.raises(ScenarioError, match="smaller than domain.half_length"):
        rod(domain={"half_length": 0.5})


def test_output_after_end_is_refused():
    with pytest.raises(ScenarioError, match=r"time: .*after time\.end"):
        cylinder(time={"end": 100.0, "outputs": [50.0, 200.0]})


def test_outputs_must_increase():
    with pytest.raises(ScenarioError, match="strictly increasing"):
        cylinder(time={"end": 100.0, "outputs": [50.0, 50.0]})


def test_unresolved_source_names_the_minimum_spacing():
    with pytest.raises(ScenarioError, match=r"spacing must be at most 0\.5 m"):
        cylinder(particles={"spacing": 0.6}, domain={"radius": 5.0})


def test_bad_files_give_one_line(tmp_path):
    missing = tmp_path / "nope.yaml"
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(missing)
    broken = tmp_path / "broken.yaml"
    broken.write_text("scene: [\n")
    with pytest.raises(ScenarioError, match="not valid YAML") as info:
        load_scenario(broken)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("text, line", [("scene: cylinder\nsource: {radius: 1\n", 2), ("a: 1\nb: [\n", 2),
                                        ("a: 1\n  b: 2\nc: 3\n", 2)])
def test_bad_yaml_names_a_line_the_file_has(tmp_path, text, line):
    broken = tmp_path / "broken.yaml"
    broken.write_text(text)
    with pytest.raises(ScenarioError, match=rf"not valid YAML at line {line}$"):
        load_scenario(broken)


def test_schema_is_json_and_forbids_extra_keys():
    schema = json.loads(json.dumps(json_schema()))
    assert schema["$defs"]["Rod"]["additionalProperties"] is False
    assert "moisture_diffusivity" not in schema["$defs"]["RodMaterial"]["properties"]
