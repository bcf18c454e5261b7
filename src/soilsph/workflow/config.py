"""The pipeline's settings (config/config.yaml), validated like a scenario is."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from ..scenario import ScenarioError
from .sweeps import PARAMETERS

SweepParameter = Literal[tuple(PARAMETERS)]  # type: ignore[valid-type]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Sweep(_Model):
    base: str = Field(description="scene file under config/scenes/, without .yaml")
    fixed: dict[str, Any] = Field(default_factory=dict, description="section.key: value, for every point")
    vary: dict[SweepParameter, list] = Field(description="parameter: values; the points are their product")

    @field_validator("vary")
    @classmethod
    def _non_empty(cls, vary):
        for name, values in vary.items():
            if not values:
                raise ValueError(f"{name}: give at least one value")
        return vary


class ArrangementFigures(_Model):
    base: str = "cylinder"
    spacing: float = Field(0.1, gt=0, description="m; coarse, so each particle is visible")
    domain_radius: float = Field(1.0, gt=0, description="m")


class PipelineConfig(_Model):
    scenes: list[str] = Field(min_length=1, description="scene files run as they are")
    rod_scene: str = "rod"
    cylinder_scene: str = "cylinder"
    arrangement_figures: ArrangementFigures = ArrangementFigures()
    atlas: str = Field("small", description="which entry of sweep_sets the pipeline runs")
    sweep_sets: dict[str, dict[str, Sweep]] = Field(default_factory=dict)
    stability_report: bool = True

    @property
    def sweeps(self) -> dict[str, Sweep]:
        if self.atlas not in self.sweep_sets:
            raise ScenarioError(f"config: atlas: {self.atlas!r} is not one of {sorted(self.sweep_sets)}")
        return self.sweep_sets[self.atlas]


def validate_config(data: dict, root: str | Path = ".") -> PipelineConfig:
    try:
        cfg = PipelineConfig.model_validate(data)
    except ValidationError as err:
        first = err.errors()[0]
        raise ScenarioError(f"config: {'.'.join(map(str, first['loc']))}: {first['msg']}") from None
    root = Path(root)
    named = set(cfg.scenes) | {cfg.rod_scene, cfg.cylinder_scene, cfg.arrangement_figures.base}
    named |= {s.base for sweeps in cfg.sweep_sets.values() for s in sweeps.values()}
    cfg.sweeps  # noqa: B018  (checks the selected set exists)
    for scene in named:
        if not (root / "config" / "scenes" / f"{scene}.yaml").is_file():
            raise ScenarioError(f"config: scene {scene!r} has no file config/scenes/{scene}.yaml")
    return cfg


def load_config(path: str | Path, atlas: str | None = None) -> PipelineConfig:
    path = Path(path)
    data = yaml.safe_load(path.read_text())
    if atlas:
        data["atlas"] = atlas
    return validate_config(data, path.parent.parent)
