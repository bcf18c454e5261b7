"""Ground as it is posed (soilsph.materials and the scenes): materials by region, heat-only
scenes, sources in the material they lie in, the one-line refusals, and the results a
scenario of several materials writes."""

import numpy as np
import pytest

from conftest import scene_dict
from soilsph import parse_scenario, simulate
from soilsph.run import Engine
from soilsph.scenario import ScenarioError, scenario_from_json

SOIL = {"conductivity": 1.0, "heat_capacity": 2.0e6, "moisture_diffusivity": 1.5e-6,
        "thermal_moisture_diffusivity": 1e-8}
BACKFILL = {"conductivity": 1.6, "heat_capacity": 1.8e6, "moisture_diffusivity": 1.0e-6,
            "thermal_moisture_diffusivity": 5e-9}
SUBSOIL = {"conductivity": 1.4, "heat_capacity": 2.4e6, "moisture_diffusivity": 8e-7,
           "thermal_moisture_diffusivity": 6e-9}
TRENCH = [{"material": "subsoil", "layer": {"top": 0.6}},
          {"material": "backfill", "rectangle": {"x": [-0.3, 0.3], "depth": [0.2, 0.5]}}]


def small_buried(**changes):
    """The buried scene's cables in a 1 m x 1 m trench of uniform soil at R/2.5, a day, as a
    mapping to change."""
    d = scene_dict("buried")
    d["material"] = dict(SOIL)
    del d["materials"], d["regions"]
    d["domain"] = {"half_width": 0.5, "depth": 1.0}
    d["particles"]["spacing"] = 0.02
    d["time"] = {"end": 86400.0, "outputs": [43200.0, 86400.0], "integrator": "krylov"}
    d.update(changes)
    return d


def layered(**changes):
    return small_buried(material=dict(SOIL), materials={"backfill": dict(BACKFILL), "subsoil": dict(SUBSOIL)},
                        regions=[dict(r) for r in TRENCH], **changes)


def heat_only(d):
    for m in [d["material"], *d.get("materials", {}).values()]:
        m.pop("moisture_diffusivity", None)
        m.pop("thermal_moisture_diffusivity", None)
    d["initial"] = {"temperature": d["initial"]["temperature"]}
    return d


@pytest.mark.parametrize("scene", ["cylinder", "buried"])
def test_a_material_without_moisture_keys_runs_heat_alone_and_writes_no_moisture(scene):
    d = heat_only(small_buried() if scene == "buried" else scene_dict("cylinder"))
    if scene == "cylinder":
        d["domain"]["radius"], d["particles"]["spacing"] = 2.5, 0.1
        d["time"] = {"end": 86400.0, "outputs": [86400.0], "integrator": "krylov"}
    sc = parse_scenario(d)
    assert not sc.has_moisture and "moisture" not in sc.to_json()
    ds = simulate(sc)
    assert not [name for name in ds.variables if "moisture" in name]
    assert float(ds.temperature_error_l2.max()) < 2e-2
    assert scenario_from_json(ds.attrs["scenario"]) == sc


def test_one_material_split_into_two_regions_of_the_same_properties_is_the_same_run():
    """Every particle's coefficients are then equal, so the uniform fast path runs: the
    same bits; through the general path (per particle, interface terms) the same to
    round-off."""
    plain = small_buried(material=dict(SOIL))
    split = small_buried(material=dict(SOIL), materials={"twin": dict(SOIL)},
                         regions=[{"material": "twin", "layer": {"top": 0.4}}])
    one, two = (parse_scenario(d) for d in (plain, split))
    a, b = simulate(one), simulate(two)
    for name in ("temperature", "moisture", "source_temperature"):
        np.testing.assert_array_equal(a[name].values, b[name].values)
    engine = Engine.build(two)
    props = two.properties(engine.particles)
    from soilsph.engine.physics import Physics

    general = Physics.of(engine.operator, engine.particles, props, engine.physics.source, engine.physics.forcing,
                         general=True)
    n = general.size
    fields = [np.zeros(n), np.zeros(n), np.empty(n), np.empty(n)]
    fast = [np.zeros(n), np.zeros(n), np.empty(n), np.empty(n)]
    dt = 0.5 * engine.physics.explicit_step_limit()
    general.euler_steps(dt, 30, *fields)
    engine.physics.euler_steps(dt, 30, *fast)
    for x, y in zip(fields[:2], fast[:2]):
        assert np.abs(x - y).max() <= 1e-12 * np.abs(y).max()


def test_a_source_heats_at_power_per_area_in_the_material_it_lies_in():
    """A strength (K/s) is the rise of the material at the source's centre: its power is
    strength x that material's heat capacity x area, and the file records both; the heat
    put in is the power, whatever the materials of the particles that share it."""
    d = layered()
    d["sources"] = [{"name": "cable", "x": 0.0, "depth": 0.35, "radius": 0.05, "strength": 1e-3}]
    sc = parse_scenario(d)
    area = np.pi * 0.05**2
    assert sc.sources[0].power == pytest.approx(1e-3 * BACKFILL["heat_capacity"] * area, rel=1e-12)
    engine = Engine.build(sc)
    props = sc.properties(engine.particles)
    n = engine.physics.size
    heat = np.sum(engine.particles.volume[:n] * props.heat_capacity[:n] * engine.physics.source)
    assert heat == pytest.approx(sc.sources[0].power, rel=1e-9)
    given = dict(d, sources=[{"name": "cable", "x": 0.0, "depth": 0.35, "radius": 0.05, "power": 20.0}])
    assert parse_scenario(given).sources[0].strength == pytest.approx(20.0 / (BACKFILL["heat_capacity"] * area))


def test_ground_of_several_materials_writes_its_fields_and_no_exact_solution_it_does_not_have():
    sc = parse_scenario(layered())
    ds = simulate(sc)
    assert {"temperature", "moisture", "source_temperature", "source_moisture"} <= set(ds.data_vars)
    assert not [name for name in ds.variables if "exact" in name or "error" in name]
    assert scenario_from_json(ds.attrs["scenario"]) == sc
    # The backfill conducts better than the soil it replaces: the cables run cooler than in
    # the soil alone, by a margin the coarse lattice does not blur.
    plain = simulate(parse_scenario(small_buried(material=dict(SOIL))))
    assert float(ds.source_temperature.max()) < float(plain.source_temperature.max()) - 0.05


@pytest.mark.parametrize("change, message", [
    ({"regions": [{"material": "backfil", "layer": {"top": 0.6}}]}, r"^regions\.0\.material: 'backfil' is not a material"),
    ({"regions": TRENCH[:1]}, r"^materials\.backfill: no region is filled with it"),
    ({"material": {"thermal_diffusivity": 5e-7, "moisture_diffusivity": 1.5e-6, "thermal_moisture_diffusivity": 1e-8}},
     r"^material\.heat_capacity: with regions, every material gives conductivity and heat_capacity"),
    ({"materials": {"backfill": {"conductivity": 1.6, "heat_capacity": 1.8e6}, "subsoil": dict(SUBSOIL)}},
     r"^materials\.backfill\.moisture_diffusivity: every material has moisture keys or none does"),
    ({"regions": [{"material": "subsoil", "layer": {"top": 0.6}, "disk": {"x": 0, "depth": 0.5, "radius": 0.1}},
                  TRENCH[1]]}, r"^regions\.0\..*a region fills exactly one shape"),
    ({"regions": [TRENCH[0], {"material": "backfill", "rectangle": {"x": [0.3, -0.3], "depth": [0.2, 0.5]}}]},
     r"^regions\.1\.rectangle\.x: the rectangle's sides must increase"),
    ({"regions": [TRENCH[0], {"material": "backfill", "annulus": {"x": 0, "depth": 0.5, "inner": 0.2, "outer": 0.1}}]},
     r"^regions\.1\.annulus\.outer: the annulus's radii must increase"),
    ({"regions": [TRENCH[0], {"material": "backfill", "layer": {"top": 0.5, "bottom": 0.4}}]},
     r"^regions\.1\.layer\.bottom: the layer's top and bottom depths must increase"),
    ({"materials": {"back fill": dict(BACKFILL), "subsoil": dict(SUBSOIL)}}, r"^materials\.back fill: 'back fill' is no material name"),
    ({"regions": [TRENCH[0], {"material": "backfill", "interval": {"x": [0, 1]}}]}, r"^regions\.1\.interval: unknown key"),
])
def test_ground_that_cannot_be_posed_is_refused_in_one_line(change, message):
    d = layered()
    d.update(change)
    with pytest.raises(ScenarioError, match=message):
        parse_scenario(d)


def test_the_initial_water_content_follows_the_materials():
    d = heat_only(layered())
    d["initial"]["moisture"] = 0.2
    with pytest.raises(ScenarioError, match=r"^initial\.moisture: the materials have no moisture keys"):
        parse_scenario(d)
    d = layered()
    del d["initial"]["moisture"]
    with pytest.raises(ScenarioError, match=r"^initial\.moisture: the materials have moisture keys"):
        parse_scenario(d)


def test_the_cylinder_and_the_rod_take_their_own_shapes():
    cyl = scene_dict("cylinder")
    cyl["material"], cyl["materials"] = dict(SOIL), {"ring": dict(BACKFILL)}
    cyl["regions"] = [{"material": "ring", "annulus": {"inner": 0.5, "outer": 0.8}}]
    assert parse_scenario(cyl).regions[0].annulus.outer == 0.8
    cyl["regions"] = [{"material": "ring", "layer": {"top": 0.5}}]
    with pytest.raises(ScenarioError, match=r"^regions\.0\.layer: unknown key for a cylinder scene"):
        parse_scenario(cyl)
    rod = scene_dict("rod")
    rod["material"] = {"conductivity": 1.0, "heat_capacity": 100.0}
    rod["materials"] = {"clay": {"conductivity": 0.5, "heat_capacity": 80.0}}
    rod["regions"] = [{"material": "clay", "interval": {"x": [0.8, 2.0]}}]
    sc = parse_scenario(rod)
    index = sc.particle_materials(sc.build_particles())
    x = sc.build_particles().position[:, 0]
    assert np.all(index[(x >= 0.8) & (x <= 2.0)] == 1) and np.all(index[x < 0.8] == 0)
    # and it runs: the source heats its stretch at its own material's capacity
    rod["time"].update(end=0.01, outputs=[0.01])
    rod["time"].pop("step", None)
    ds = simulate(parse_scenario(rod), exact=False)
    assert float(ds.temperature.max()) > rod["initial"]["temperature"]


def test_the_maps_show_the_materials_and_where_they_meet(tmp_path, monkeypatch):
    from soilsph import write
    from soilsph.workflow import figures

    d = layered()
    d["time"] = {"end": 86400.0, "outputs": [86400.0], "integrator": "euler"}
    ds = simulate(parse_scenario(d))
    assert ds.material.attrs["flag_meanings"] == "material backfill subsoil"
    index = ds.material.values
    depth = -ds.y.values
    assert np.all(index[depth > 0.6] == 2) and np.all(index[(depth < 0.6) & (np.abs(ds.x.values) > 0.3)] == 0)
    kept = []
    monkeypatch.setattr(figures, "_save", lambda fig, output: kept.append(fig))
    figures.draw("buried_maps", str(write(ds, tmp_path / "layered.nc")), output=tmp_path / "maps.png")
    titles = [ax.get_title() for ax in kept[0].axes]
    assert "materials (by particle centre)" in titles
    legend = [t.get_text() for ax in kept[0].axes if ax.get_legend() for t in ax.get_legend().get_texts()]
    assert legend == ["soil: k = 1 W/(m K)", "backfill: k = 1.6 W/(m K)", "subsoil: k = 1.4 W/(m K)"]


def test_a_sweep_of_a_regions_property_draws_the_hottest_source_against_it(tmp_path, monkeypatch):
    import yaml

    from soilsph import write
    from soilsph.workflow import figures
    from soilsph.workflow import sweeps as atlas

    scene = tmp_path / "trench.yaml"
    scene.write_text(yaml.safe_dump(layered()))
    sweep = atlas.Sweep(base="trench", fixed={"time": {"integrator": "steady"}, "sources.0.strength": 2e-3,
                                              "sources.1.strength": 2e-3, "sources.2.strength": 2e-3},
                        vary={"materials.backfill.conductivity": [1.0, 2.0, 3.0]}, figures=["response"],
                        label="backfill conductivity (W/(m K))")
    points = atlas.sweep_points("backfill", sweep, scene)
    runs = []
    for k, point in enumerate(points):
        runs.append(tmp_path / f"{k}.nc")
        atlas.run_point(point, runs[-1])
    gathered = atlas.gather("backfill", sweep, points, runs)
    hottest = gathered.hottest_source_temperature.values[:, -1]
    assert np.all(np.diff(hottest) < 0), hottest  # a backfill that conducts better cools the cables
    csv, md = atlas.table(gathered)
    assert "hottest_source_temperature" in csv.splitlines()[0] and f"{hottest[0]:.4g}" in csv
    kept = []
    monkeypatch.setattr(figures, "_save", lambda fig, output: kept.append(fig))
    figures.draw("response", str(write(gathered, tmp_path / "gathered.nc")), output=tmp_path / "response.png")
    ax = kept[0].axes[0]
    x, y = ax.lines[0].get_data()
    np.testing.assert_array_equal(x, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(y, hottest)
    assert ax.get_xlabel() == "backfill conductivity (W/(m K))"


#: Each time stepper's step on the layered trench, in explicit limits, and its bound on the
#: largest difference from Krylov's exact-in-time answer, relative to the largest rise.
AGREEMENT = {"euler": (0.5, 6e-3), "rkl2": (20.0, 4e-3), "trbdf2": (20.0, 5e-3)}


@pytest.mark.parametrize("integrator", sorted(AGREEMENT))
def test_every_integrator_agrees_and_conserves_heat_and_water_in_insulated_layered_ground(integrator):
    """Every edge insulated: what the sources put in stays (sum V C theta), and no water is
    made or lost (sum V w), for every integrator across three materials; each agrees with
    Krylov's one Arnoldi basis."""
    d = layered(surface="insulated", sides="insulated")
    d["sources"] = [{"name": "cable", "x": 0.0, "depth": 0.35, "radius": 0.05, "strength": 1e-3}]
    d["time"] = {"end": 43200.0, "outputs": [21600.0, 43200.0], "integrator": "krylov"}
    reference = simulate(parse_scenario(d))
    engine = Engine.build(parse_scenario(d))
    factor, bound = AGREEMENT[integrator]
    d["time"] = {**d["time"], "integrator": integrator, "step": factor * engine.physics.explicit_step_limit()}
    sc = parse_scenario(d)
    ds = simulate(sc)
    props = sc.properties(engine.particles)
    n = engine.physics.size
    volume, capacity = engine.particles.volume[:n], props.heat_capacity[:n]
    heat_rate = np.sum(volume * capacity * engine.physics.source)
    for k, t in enumerate(sc.time.outputs):
        for run in (ds, reference):
            theta = run.temperature.values[k] - sc.initial.temperature
            w = run.moisture.values[k] - sc.initial.moisture
            assert np.sum(volume * capacity * theta) == pytest.approx(heat_rate * t, rel=1e-9)
            assert abs(np.sum(volume * w)) <= 1e-10 * np.sum(volume * np.abs(w))
    rise = np.abs(reference.temperature.values - sc.initial.temperature).max()
    assert np.abs(ds.temperature.values - reference.temperature.values).max() <= bound * rise
    change = np.abs(reference.moisture.values - sc.initial.moisture).max()
    assert np.abs(ds.moisture.values - reference.moisture.values).max() <= bound * change
