"""The scenes: one module each, its pydantic model and everything that follows from it
(particles, source shares, exact fields, error region).  A new scene is one module here
and its entry in ``SCENES``; ``soilsph.scenario`` validates against their union."""

from __future__ import annotations

from typing import Annotated, Union

from pydantic import Field

from .base import Scene
from .buried import Buried
from .cylinder import Cylinder
from .rod import Rod

#: Every scene by its ``scene:`` tag.
SCENES: dict[str, type[Scene]] = {"rod": Rod, "cylinder": Cylinder, "buried": Buried}

#: A scenario is one of the scenes, told apart by its ``scene`` key.
Scenario = Annotated[Union[tuple(SCENES.values())], Field(discriminator="scene")]

__all__ = ["SCENES", "Scenario", "Scene", "Rod", "Cylinder", "Buried"]
