import math

import numpy as np
import pytest

from soilsph.engine import geometry

PLANE = ["rectangular", "staggered", "annular"]
RULES = ["volume_fraction", "centre"]


def build(arrangement, spacing=0.05, radius=2.0, source=0.5, rule="volume_fraction", depth=0.15):
    return geometry.PLANE_ARRANGEMENTS[arrangement](spacing, radius, depth, source, rule)


@pytest.mark.parametrize("spacing", [0.1, 0.05, 0.03, 0.0125])
def test_annular_volumes_sum_to_the_domain_area(spacing):
    p = build("annular", spacing=spacing, radius=2.3)
    assert abs(p.volume[: p.n_inner].sum() / (math.pi * 2.3**2) - 1) < 1e-9


def test_annular_rings_have_exactly_equal_radial_spacing_and_near_equal_arcs():
    p = build("annular", spacing=0.05, radius=2.0)
    radii = np.unique(np.round(p.radius[: p.n_inner], 12))
    assert np.allclose(np.diff(radii), 0.05, rtol=0, atol=1e-12)
    for r in radii[1:]:
        count = np.sum(np.isclose(p.radius[: p.n_inner], r))
        arc = 2 * math.pi * r / count
        assert abs(arc / 0.05 - 1) < 0.5 / (2 * math.pi * r / 0.05) + 1e-12


@pytest.mark.parametrize("arrangement", PLANE)
def test_lattice_volumes_are_one_cell(arrangement):
    p = build(arrangement)
    if arrangement != "annular":
        assert np.all(p.volume == 0.05**2)
    assert abs(p.volume[: p.n_inner].sum() / (math.pi * 4) - 1) < 0.01


@pytest.mark.parametrize("arrangement", PLANE)
@pytest.mark.parametrize("source", [0.5, 0.4321])
def test_volume_fraction_rule_delivers_the_exact_heat(arrangement, source):
    p = build(arrangement, source=source)
    total = np.sum(p.volume[: p.n_inner] * p.source_fraction)
    assert abs(total / (math.pi * source**2) - 1) < 1e-6


@pytest.mark.parametrize("half_width", [0.5, 0.4321])
def test_rod_volume_fraction_delivers_the_exact_heat(half_width):
    p = geometry.line(0.005, 2.0, 0.015, half_width, "volume_fraction")
    assert abs(np.sum(p.volume[: p.n_inner] * p.source_fraction) / (2 * half_width) - 1) < 1e-6


def test_centre_rule_staircases_the_rectangular_source():
    p = build("rectangular", rule="centre")
    assert set(np.unique(p.source_fraction)) == {0.0, 1.0}
    total = np.sum(p.volume[: p.n_inner] * p.source_fraction)
    assert abs(total / (math.pi * 0.25) - 1) > 1e-3


def test_annular_source_edge_is_a_ring_boundary():
    vf, centre = build("annular", rule="volume_fraction"), build("annular", rule="centre")
    assert np.array_equal(vf.source_fraction, centre.source_fraction)


@pytest.mark.parametrize("arrangement", PLANE)
def test_held_layer_is_a_full_support_deep(arrangement):
    depth = 0.15
    p = build(arrangement, depth=depth)
    held = p.radius[p.n_inner:]
    assert held.min() > 2.0 - 1e-12
    assert held.max() >= 2.0 + depth
    assert np.all(p.radius[: p.n_inner] <= 2.0 + 1e-9)
