"""Every registered scene answers the interface the engine, the Dataset, the cost estimate
and the figures ask, on its own shipped file made coarse: new scenes join by registering."""

import numpy as np
import pytest

from soilsph import budget, simulate
from soilsph.scenario import parse_scenario, scenario_from_json
from soilsph.scenes import SCENES, Scene

from conftest import SCENES as SCENE_FILES, uniform_dict

#: A coarse, short version of each scene's file: seconds, not minutes.
COARSE = {
    "rod": {"particles": {"spacing": 0.05}, "time": {"end": 0.5, "outputs": [0.25, 0.5], "step": None}},
    "cylinder": {"particles": {"spacing": 0.1}, "domain": {"radius": 2.0},
                 "time": {"end": 86400.0, "outputs": [43200.0, 86400.0]}},
    "buried": {"particles": {"spacing": 0.025}, "time": {"end": 172800.0, "outputs": [86400.0, 172800.0]}},
}


def coarse(name: str) -> Scene:
    d = uniform_dict(name)  # the ground whose exact solution each scene knows
    for key, value in COARSE.get(name, {}).items():
        d[key] = {**d[key], **value}
    return parse_scenario(d)


@pytest.fixture(scope="module", params=sorted(SCENES))
def scene(request):
    return coarse(request.param)


def test_every_scene_has_a_file_and_a_coarse_version():
    """A file named after each scene; the other files (drying.yaml, ...) are scenes of these."""
    from soilsph import load_scenario

    files = {p.stem: p for p in SCENE_FILES.glob("*.yaml")}
    assert set(SCENES) <= set(files)
    assert all(load_scenario(path).scene in SCENES for path in files.values())
    assert set(COARSE) <= set(SCENES)


def test_the_stored_json_rebuilds_the_same_scene(scene):
    again = scenario_from_json(scene.to_json())
    assert type(again) is type(scene) and again == scene


def test_particles_source_and_exact_fields_agree_in_shape(scene):
    parts = scene.build_particles()
    n = parts.n_inner
    assert parts.dim == scene.dimension
    assert scene.source_term(parts).shape[-1] == n
    times = scene.time.outputs[-2:]
    theta, w = scene.exact_fields(parts, times)
    assert theta.shape == (len(times), n) and np.all(np.isfinite(theta)) and theta.max() > 0
    assert (w is not None) == scene.has_moisture and (w is None or w.shape == theta.shape)
    region = scene.error_region(parts)
    assert region.shape == (n,) and region.any() and scene.error_region_label()


def test_the_source_width_is_resolved_and_named(scene):
    assert scene.source_width >= 2 * scene.particles.spacing * (1 - 1e-12)
    assert scene.source_symbol and scene.source_symbol.isalpha()


def test_the_cost_estimate_counts_the_particles_built(scene):
    parts = scene.build_particles()
    est = budget.estimate(scene)
    assert est.particles == pytest.approx(parts.n_inner, rel=0.05)
    assert scene.held_slowest_rate(parts.spacing) > 0


def test_a_run_carries_the_scene_attributes_and_matches_its_exact_solution(scene):
    ds = simulate(scene)
    assert ds.attrs["error_region"] == scene.error_region_label()
    for key, value in scene.result_attrs(scene.build_particles()).items():
        assert ds.attrs[key] == value
    assert float(ds.temperature_error_l2.max()) < 5e-2  # coarse: a few spacings per source
    assert ("moisture" in ds) == scene.has_moisture
