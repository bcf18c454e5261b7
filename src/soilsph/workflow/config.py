"""The pipeline's settings (config/config.yaml), validated like a scenario is."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError

from ..scenario import ScenarioError, read_yaml
from . import sweeps
from .sweeps import Sweep

#: Where the scene files live, below the project's folder (the one that holds config/).
SCENE_FOLDER = Path("config") / "scenes"


def scene_file(root: str | Path, name: str) -> Path:
    """The file of the scene ``name`` in the project at ``root``."""
    return Path(root) / SCENE_FOLDER / f"{name}.yaml"


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ArrangementFigures(_Model):
    base: str = "cylinder"
    spacing: float = Field(0.1, gt=0, description="m; coarse, so each particle is visible")
    domain_radius: float = Field(1.0, gt=0, description="m")


class PipelineConfig(_Model):
    scenes: list[str] = Field(min_length=1, description="scene files run as they are")
    rod_scene: str = "rod"
    cylinder_scene: str = "cylinder"
    buried_scene: str | None = Field("buried", description="the buried scene's maps and source temperatures; null: none")
    drying_scene: str | None = Field(None, description="a cylinder in soil that dries: its maps; null: none")
    drying_linear_scene: str | None = Field(None, description="drying_scene's soil with its properties held: "
                                                              "the source temperatures side by side")
    arrangement_figures: ArrangementFigures = ArrangementFigures()
    atlas: str = Field("small", description="which entry of sweep_sets the pipeline runs")
    sweep_sets: dict[str, dict[str, Sweep]] = Field(default_factory=dict)
    stability_report: bool = True
    _root: Path = PrivateAttr(Path("."))

    def scene_file(self, name: str) -> Path:
        return scene_file(self._root, name)

    @property
    def sweeps(self) -> dict[str, Sweep]:
        if self.atlas not in self.sweep_sets:
            raise ScenarioError(f"config: atlas: {self.atlas!r} is not one of {sorted(self.sweep_sets)}")
        return self.sweep_sets[self.atlas]

    def sweep(self, name: str) -> Sweep:
        if name not in self.sweeps:
            raise ScenarioError(f"config: sweep {name!r} is not one of {sorted(self.sweeps)} (atlas {self.atlas!r})")
        return self.sweeps[name]

    def sweep_points(self, name: str) -> list[sweeps.SweepPoint]:
        """Every point of the sweep ``name``, each with the complete scenario it runs."""
        sweep = self.sweep(name)
        return sweeps.sweep_points(name, sweep, self.scene_file(sweep.base))

    def sweep_point(self, name: str, point: str) -> sweeps.SweepPoint:
        """The point of the sweep ``name`` that the path ``point`` (``sweeps.point_name``) names."""
        sweep = self.sweep(name)
        return sweeps.find_point(name, sweep, self.scene_file(sweep.base), point)


def validate_config(data: dict, root: str | Path = ".") -> PipelineConfig:
    try:
        cfg = PipelineConfig.model_validate(data)
    except ValidationError as err:
        first = err.errors()[0]
        where = ".".join(map(str, first["loc"]))
        raise ScenarioError(f"config: {where}: {first['msg'].removeprefix('Value error, ')}") from None
    cfg._root = Path(root)
    named = set(cfg.scenes) | {cfg.rod_scene, cfg.cylinder_scene, cfg.arrangement_figures.base}
    named |= {cfg.buried_scene, cfg.drying_scene, cfg.drying_linear_scene} - {None}
    named |= {s.base for each in cfg.sweep_sets.values() for s in each.values()}
    cfg.sweeps  # noqa: B018  (checks the selected set exists)
    for scene in named:
        if not cfg.scene_file(scene).is_file():
            raise ScenarioError(f"config: scene {scene!r} has no file {scene_file('', scene)}")
    return cfg


def load_config(path: str | Path, atlas: str | None = None) -> PipelineConfig:
    """Read config/config.yaml under the scenario files' rules (UTF-8, no duplicate keys,
    bounded aliases) and validate it."""
    path = Path(path)
    data = read_yaml(path)
    if atlas:
        data["atlas"] = atlas
    try:
        return validate_config(data, path.parent.parent)
    except ScenarioError as err:
        raise ScenarioError(f"{path}: {str(err).removeprefix('config: ')}") from None
