"""Shared scenario builders: the repository's scene files, shrunk where a test needs speed."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

from soilsph import parse_scenario
from soilsph.scenario import read_yaml

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "config" / "scenes"


def scene_dict(name: str) -> dict:
    return read_yaml(SCENES / f"{name}.yaml")


def scene(name: str, **changes) -> object:
    """The repository's scene ``name`` with nested overrides, e.g. particles={"arrangement": ...}."""
    d = copy.deepcopy(scene_dict(name))
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(d.get(key), dict):
            d[key].update(value)
        else:
            d[key] = value
    return parse_scenario(d)


def cylinder(**changes) -> object:
    return scene("cylinder", **changes)


def rod(**changes) -> object:
    return scene("rod", **changes)


FIVE_DAYS = 432000.0


@pytest.fixture
def short_cylinder():
    """R/5 on a 2.5 m disk to one day: about 2,000 particles, well under a second."""
    return cylinder(domain={"radius": 2.5}, particles={"spacing": 0.1},
                    time={"end": 86400.0, "outputs": [43200.0, 86400.0], "integrator": "euler", "step": None})
