import codecs
import json
import math
import re

import pytest

from soilsph import ScenarioError, load_scenario, parse_scenario
from soilsph.scenario import json_schema, read_yaml, scenario_from_json, shown

from conftest import SCENES, cylinder, rod, scene_dict


@pytest.mark.parametrize("name", ["rod", "cylinder", "buried"])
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
    ("material", "thermal_diffusivity", 0.0, "at least 1e-15"),
    ("material", "moisture_diffusivity", -1e-6, "at least 1e-15"),
    ("material", "thermal_moisture_diffusivity", -1e-9, "at least 0"),
    ("material", "thermal_diffusivity", math.inf, "finite"),
    ("material", "thermal_diffusivity", math.nan, "finite"),
    ("initial", "moisture", 1.5, "at most 1"),
    ("initial", "moisture", -0.1, "at least 0"),
    ("initial", "temperature", -273.15, "more than -273.15"),
    ("particles", "spacing", 0.0, "at least 1e-06"),
    ("particles", "arrangement", "hexagonal", "rectangular"),
    ("particles", "kernel", "quintic", "gaussian"),
    ("particles", "weight_precision", "float16", "float64"),
    ("domain", "radius", -5.0, "at least 1e-06"),
    ("source", "strength", -1.0, "at least 0"),
])
def test_cylinder_bounds_name_the_field(section, key, value, reason):
    d = scene_dict("cylinder")
    d[section][key] = value
    with pytest.raises(ScenarioError, match=rf"^{section}\.{key}: .*{reason}"):
        parse_scenario(d)


# Every numeric field of both scenes, and whether a value just above zero (a subnormal)
# is a physical one there.
NUMERIC_FIELDS = [
    ("rod", "material", "thermal_diffusivity", False),
    ("rod", "initial", "temperature", True),
    ("rod", "source", "half_width", False),
    ("rod", "source", "strength", False),
    ("rod", "domain", "half_length", False),
    ("rod", "particles", "spacing", False),
    ("rod", "particles", "smoothing_ratio", False),
    ("rod", "time", "end", False),
    ("rod", "time", "step", False),
    ("cylinder", "material", "moisture_diffusivity", False),
    ("cylinder", "material", "thermal_moisture_diffusivity", False),
    ("cylinder", "initial", "moisture", True),
    ("cylinder", "source", "radius", False),
    ("cylinder", "domain", "radius", False),
]


def _with(name, section, key, value):
    d = scene_dict(name)
    d[section][key] = value
    return d


LAW_KEYS = ("conductivity", "heat_capacity", "moisture_diffusivity", "thermal_moisture_diffusivity")


@pytest.mark.parametrize("name, section, key, tiny_ok", NUMERIC_FIELDS)
@pytest.mark.parametrize("value", [True, False, "1e-6", "2.592e7", "1_000", "1,5", "0x10", None, [1.0], {"a": 1}])
def test_numeric_fields_take_numbers_only(name, section, key, tiny_ok, value):
    if value is None and key == "step":
        assert parse_scenario(_with(name, section, key, value)).time.step is None  # absent: the engine picks
        return
    if value is None and key in ("moisture_diffusivity", "thermal_moisture_diffusivity", "moisture"):
        # Absent, as a heat-only material's: refused here only because the rest has moisture.
        with pytest.raises(ScenarioError, match=r"come together|initial water content is needed"):
            parse_scenario(_with(name, section, key, value))
        return
    if isinstance(value, dict) and section == "material" and name != "rod" and key in LAW_KEYS:
        # A mapping is a law (soilsph.laws), and the law names what it does not know.
        with pytest.raises(ScenarioError, match=rf"^{section}\.{key}\.a: unknown key"):
            parse_scenario(_with(name, section, key, value))
        return
    with pytest.raises(ScenarioError, match=rf"^{section}\.{key}: .*(valid number|got)"):
        parse_scenario(_with(name, section, key, value))


@pytest.mark.parametrize("name, section, key, tiny_ok", NUMERIC_FIELDS)
@pytest.mark.parametrize("value", [1e308, -1e308, 10**400, math.inf, -math.inf, math.nan, 1e-320])
def test_numeric_fields_refuse_the_ends_of_the_float_range(name, section, key, tiny_ok, value):
    if value == 1e-320 and tiny_ok:
        assert parse_scenario(_with(name, section, key, value))
        return
    with pytest.raises(ScenarioError, match=rf"^{section}\.{key}: ") as info:
        parse_scenario(_with(name, section, key, value))
    assert not re.search(r"\d{8}", str(info.value)), "numbers are shown to a few digits"


def test_output_times_name_their_own_field():
    with pytest.raises(ScenarioError, match=r"^time\.outputs\.1: .*at least 1e-09"):
        cylinder(time={"end": 100.0, "outputs": [50.0, 1e-320]})
    with pytest.raises(ScenarioError, match=r"^time\.outputs\.0: .*valid number"):
        cylinder(time={"end": 100.0, "outputs": ["50"]})


def test_ints_are_numbers():
    sc = cylinder(initial={"temperature": 20, "moisture": 0}, time={"end": 100, "outputs": [50, 100]})
    assert isinstance(sc.time.end, float) and sc.time.outputs == [50.0, 100.0]


def test_messages_round_numbers_so_the_printed_bound_is_allowed():
    assert (shown(0.0015228813559322034), shown(0.0015228813559322034, "down")) == ("0.001523", "0.001522")
    assert shown(1 / 3, "up") == "0.3334" and shown(0.5, "down") == "0.5"
    with pytest.raises(ScenarioError, match=r"spacing must be at most 0\.1666 m$"):
        cylinder(source={"radius": 1 / 6}, particles={"spacing": 0.2})


def test_cross_field_checks_name_the_field():
    with pytest.raises(ScenarioError, match=r"^time\.outputs: output time 200 s lies after time\.end = 100 s$"):
        cylinder(time={"end": 100.0, "outputs": [50.0, 200.0]})
    with pytest.raises(ScenarioError, match=r"^source\.radius: must be smaller than domain\.radius"):
        cylinder(domain={"radius": 0.4})
    with pytest.raises(ScenarioError, match=r"^particles\.spacing: .*more than the operator can index"):
        cylinder(domain={"radius": 1e6}, particles={"spacing": 1e-2})
    with pytest.raises(ScenarioError, match=r"^particles\.spacing: .*more than the operator can index"):
        rod(domain={"half_length": 1e4}, source={"half_width": 1e-5}, particles={"spacing": 1e-6})
    with pytest.raises(ScenarioError, match=r"^time\.step: .*1e\+10 steps.*at least 1e-05 s$"):
        rod(time={"end": 1e4, "outputs": [1e4], "step": 1e-6})


def test_a_step_is_refused_where_the_integrator_takes_none():
    with pytest.raises(ScenarioError, match=r"^time\.step: krylov is exact in time"):
        rod(time={"end": 1.5, "outputs": [1.5], "step": 1e-4, "integrator": "krylov"})
    for integrator in ("euler", "trbdf2", "rkl2"):
        assert rod(time={"end": 1.5, "outputs": [1.5], "step": 1e-4, "integrator": integrator}).time.step == 1e-4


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


def test_outputs_must_increase():
    with pytest.raises(ScenarioError, match="strictly increasing"):
        cylinder(time={"end": 100.0, "outputs": [50.0, 50.0]})


def test_unresolved_source_names_the_minimum_spacing():
    with pytest.raises(ScenarioError, match=r"spacing must be at most 0\.5 m"):
        cylinder(particles={"spacing": 0.6}, domain={"radius": 5.0})


def _write(tmp_path, content):
    path = tmp_path / "scene.yaml"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return path


ROD_TEXT = (SCENES / "rod.yaml").read_text()

BAD_FILES = {
    # encoding
    "binary": (bytes(range(256)) * 4, "not text"),
    "utf-16 with BOM": (ROD_TEXT.encode("utf-16"), "UTF-16"),
    "utf-32 with BOM": (ROD_TEXT.encode("utf-32"), "UTF-16 or UTF-32"),
    "utf-16 without BOM": (ROD_TEXT.encode("utf-16-le"), "NUL bytes"),
    "latin-1": (("# Température\n" + ROD_TEXT).encode("latin-1"), r"not UTF-8 text \(byte 0xe9 at line 1\)"),
    "control character": (ROD_TEXT.replace("scene: rod", "scene: rod\x1b"), "character U\\+001B at line 4"),
    "too large": ("# " + "x" * (1 << 20) + "\n" + ROD_TEXT, "larger than 1 MiB"),
    # structure
    "empty": ("", "empty"),
    "comments only": ("# nothing\n", "empty"),
    "a list": ("- 1\n- 2\n", "holds a list"),
    "a scalar": ("rod\n", "holds text"),
    "two documents": (ROD_TEXT + "---\nscene: rod\n", "at line 26: expected a single document"),
    "deep nesting": ("a: " + "[" * 5000, "nested too deeply"),
    "broken syntax": ("scene: [\n", "not valid YAML at line 1:"),
    "a key that is not a name": (ROD_TEXT + "1.5: x\n", "the key at line 26 is not a name"),
    # YAML features
    "duplicate key": (ROD_TEXT + "scene: rod\n", r"scene: duplicate key at line 26 \(first at line 4\)"),
    "duplicate nested key": (ROD_TEXT.replace("  thermal_diffusivity: 0.01", "  thermal_diffusivity: 0.01\n"
                                              "  thermal_diffusivity: 0.02"),
                             r"material\.thermal_diffusivity: duplicate key at line 7 \(first at line 6\)"),
    "alias bomb": ("a: &a [x, x, x, x, x, x, x, x, x, x]\n"
                   + "".join(f"{c}: &{c} [{', '.join([f'*{p}'] * 10)}]\n" for p, c in zip("abcdefgh", "bcdefghi")),
                   "with its aliases written out, the value at line .* holds more than 100,000 values"),
    "too many values": ("a: [" + "1, " * 100_001 + "]\n", "a: .*holds more than 100,000 values"),
    "recursive alias": ("a: &a [*a]\n", "names a value that contains it"),
    "python tag": (ROD_TEXT.replace("strength: 5.0", "strength: !!python/object/apply:os.system [ls]"),
                   "could not determine a constructor"),
    "binary tag": (ROD_TEXT.replace("strength: 5.0", "strength: !!binary AAAA"), "could not determine a constructor"),
    "set tag": (ROD_TEXT.replace("strength: 5.0", "strength: !!set {a}"), "could not determine a constructor"),
    "bad explicit number": (ROD_TEXT.replace("strength: 5.0", "strength: !!float five"), "'five' is not a number"),
    "undefined alias": (ROD_TEXT.replace("strength: 5.0", "strength: *nothing"), "undefined alias"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_files_give_one_line_naming_the_file(tmp_path, case):
    content, reason = BAD_FILES[case]
    path = _write(tmp_path, content)
    with pytest.raises(ScenarioError, match=reason) as info:
        load_scenario(path)
    assert str(info.value).startswith(f"{path}: ") and "\n" not in str(info.value)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "nope.yaml")
    with pytest.raises(ScenarioError, match="cannot read the file"):
        load_scenario(tmp_path)


@pytest.mark.parametrize("text, value", [
    ("1e-6", 1e-6), ("2.592e7", 2.592e7), ("-.5", -0.5), ("+5", 5), ("010", 10), ("1.", 1.0),
    ("1_000", "1_000"), ("1,5", "1,5"), ("yes", "yes"), ("0x10", "0x10"), ("1:30", "1:30"),
    ("2001-12-14", "2001-12-14"), ("true", True), ("~", None), (".inf", math.inf),
])
def test_scalars_are_read_as_yaml_1_2(tmp_path, text, value):
    """YAML 1.2's reading, not PyYAML's 1.1 one: 1e-6 is a number, 1_000 and yes are text."""
    got = read_yaml(_write(tmp_path, f"a: {text}\n"))["a"]
    assert got == value and type(got) is type(value)


def test_scalar_aliases_and_a_utf8_bom_are_fine(tmp_path):
    text = ROD_TEXT.replace("end: 1.5 ", "end: &end 1.5 ").replace("[0.1, 0.5, 1.0, 1.5]", "[0.1, 0.5, 1.0, *end]")
    assert load_scenario(_write(tmp_path, text)).time.outputs[-1] == 1.5
    assert load_scenario(_write(tmp_path, codecs.BOM_UTF8 + ROD_TEXT.encode())).scene == "rod"


@pytest.mark.parametrize("override, reason", [
    ("time.end", "expected section.key=value"),
    ("=1", "expected section.key=value"),
    ("time..end=1", "expected section.key=value"),
    (".end=1", "expected section.key=value"),
    ("scene.x=1", "scene is not a section"),
    ("time.end=[", "not valid YAML"),
    ("time.end={a: 1, a: 2}", r"a: duplicate key at line 1"),
    ("time.outputs=[&a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1], &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a], "
     "&c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b], &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c], "
     "&e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]]", "holds more than 100,000 values"),
    ("time.end=!!python/name:os.system", "could not determine a constructor"),
    ("time.end=1e308", r"time\.end: must be at most 1e\+12"),
    ("time.end='1.5'", r"time\.end: Input should be a valid number \(got the text '1\.5'"),
    ("time.end=true", r"time\.end: Input should be a valid number \(got true\)"),
    ("time.step=1.0e-320", r"time\.step: must be at least 1e-09 \(got 1e-320\)"),
])
def test_bad_overrides_give_one_line_naming_the_file_and_the_override(override, reason):
    with pytest.raises(ScenarioError, match=reason) as info:
        load_scenario(SCENES / "rod.yaml", [override])
    assert str(info.value).startswith(f"{SCENES / 'rod.yaml'}: ") and "\n" not in str(info.value)


def test_overrides_read_numbers_as_yaml_1_2():
    sc = load_scenario(SCENES / "rod.yaml", ["time.step=1e-4", "particles.spacing=1e-2"])
    assert (sc.time.step, sc.particles.spacing) == (1e-4, 1e-2)


def test_overrides_number_a_lists_entries():
    sc = load_scenario(SCENES / "buried.yaml", ["sources.1.radius=0.04", "sources.2.strength=1e-3"])
    assert (sc.sources[1].radius, sc.sources[2].strength) == (0.04, 1e-3)
    for override, reason in (("sources.3.radius=0.04", r"3 is not an entry of the list \(0 to 2\)"),
                             ("sources.first.radius=0.04", "first is not an entry"),
                             ("sources.0.name.x=1", "name is not a section")):
        with pytest.raises(ScenarioError, match=reason):
            load_scenario(SCENES / "buried.yaml", [override])


@pytest.mark.parametrize("text, reason", [
    ("{", "not valid JSON"),
    ('{"scene": "rod", "scene": "rod"}', "duplicate key 'scene'"),
    ("[1, 2]", "scenario: "),
    ("[" * 100000 + "]" * 100000, "not valid JSON"),
    ('{"scene": "rod"}', "stored scenario: time: Field required"),
])
def test_bad_stored_json_gives_one_line(text, reason):
    with pytest.raises(ScenarioError, match=reason) as info:
        scenario_from_json(text)
    assert "\n" not in str(info.value)


def test_stored_json_keeps_its_numbers_strict():
    d = json.loads(load_scenario(SCENES / "rod.yaml").to_json())
    d["source"]["strength"] = "5.0"
    with pytest.raises(ScenarioError, match=r"^stored scenario: source\.strength: Input should be a valid number"):
        scenario_from_json(json.dumps(d))

@pytest.mark.parametrize("text, line", [("scene: cylinder\nsource: {radius: 1\n", 2), ("a: 1\nb: [\n", 2),
                                        ("a: 1\n  b: 2\nc: 3\n", 2)])
def test_bad_yaml_names_a_line_the_file_has(tmp_path, text, line):
    broken = tmp_path / "broken.yaml"
    broken.write_text(text)
    with pytest.raises(ScenarioError, match=rf"not valid YAML at line {line}(: |$)"):
        load_scenario(broken)


def test_schema_is_json_and_forbids_extra_keys():
    schema = json.loads(json.dumps(json_schema()))
    assert schema["$defs"]["Rod"]["additionalProperties"] is False
    rod_material = schema["$defs"]["Rod"]["properties"]["material"]["$ref"].rsplit("/", 1)[-1]
    assert "moisture_diffusivity" not in schema["$defs"][rod_material]["properties"]
