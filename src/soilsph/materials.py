"""The ground as it is: material blocks, the named materials of a scenario, and the regions
they fill (layers, backfill, a cable's own materials).

A scenario's ``material`` is the ground everywhere no region covers; ``materials`` names
further materials, each in the same form; ``regions`` lists shapes, each filled with one
named material, later entries winning.  A particle takes the material at its centre.
Each scene offers the shapes that suit it (``BuriedRegion``, ``CylinderRegion``,
``RodRegion``); every shape answers ``contains(x, y)``.
"""

from __future__ import annotations

import math
from typing import Annotated, ClassVar

import numpy as np
from pydantic import AfterValidator, Field, model_validator

from . import laws
from .labels import shown
from .parameters import Conductivity, Diffusivity, FieldProblem, HeatCapacity, Fraction, Length, Model, Position, ThermalInitial, \
    ThermalMaterial, ThermalMoistureDiffusivity

def _a_name(name: str) -> str:
    if not (name[:1].isascii() and (name[:1].isalpha() or name[:1] == "_")
            and all(c.isascii() and (c.isalnum() or c == "_") for c in name)):
        raise ValueError(f"{name!r} is no material name: letters, digits and _, not starting with a digit (a name "
                         "becomes part of a key, materials.<name>.conductivity)")
    return name


#: A material's name: it becomes part of a key, ``materials.<name>.conductivity``.
MaterialName = Annotated[str, Field(min_length=1, max_length=64), AfterValidator(_a_name)]

MOISTURE_KEYS = ("moisture_diffusivity", "thermal_moisture_diffusivity")


class Material(ThermalMaterial):
    """A soil (or a cable's material): its heat, and its moisture where it has any.  Each
    property is a number or a law (``soilsph.laws``): a table over water content, or a named
    law; a material with a law is nonlinear, and gives conductivity and heat_capacity."""

    thermal_diffusivity: Diffusivity | None = Field(
        None, description="lambda, m^2/s; or give conductivity and heat_capacity, and lambda is their ratio")
    conductivity: laws.number_or(Conductivity, laws.ConductivityLaw) | None = Field(
        None, description="k, W/(m K), or a law (a table over water content, johansen, cote_konrad, two_zone): "
                          "with heat_capacity, instead of thermal_diffusivity")
    heat_capacity: laws.number_or(HeatCapacity, laws.CapacityForm) | None = Field(
        None, description="C, volumetric, J/(m^3 K), or a law ({dry, water}: C = dry + water w, or a table): with "
                          "conductivity; it also turns a source's power into its strength")
    moisture_diffusivity: laws.number_or(Diffusivity, laws.MoistureLaw) | None = Field(
        None, description="D_w, m^2/s, or a law (a table over water content, van_genuchten); with "
                          "thermal_moisture_diffusivity, or neither for heat alone")
    thermal_moisture_diffusivity: laws.number_or(ThermalMoistureDiffusivity, laws.ThermalMoistureLaw) | None = Field(
        None, description="D_T, m^2/(s K), or a table over water content; 0 is allowed; with moisture_diffusivity, "
                          "or neither for heat alone")

    omitted = ThermalMaterial.omitted | frozenset(MOISTURE_KEYS) | {"thermal_diffusivity"}

    @model_validator(mode="before")
    @classmethod
    def _a_form(cls, data):
        if isinstance(data, dict) and all(data.get(k) is None for k in ("thermal_diffusivity", "conductivity",
                                                                          "heat_capacity")):
            raise FieldProblem("thermal_diffusivity", "Field required: give thermal_diffusivity, or conductivity and "
                                                      "heat_capacity")
        return data

    @model_validator(mode="after")
    def _both_or_neither(self):
        if (self.moisture_diffusivity is None) != (self.thermal_moisture_diffusivity is None):
            missing = MOISTURE_KEYS[self.moisture_diffusivity is not None]
            raise FieldProblem(missing, "moisture_diffusivity and thermal_moisture_diffusivity come together: give "
                                        "both for heat and moisture, or neither for heat alone")
        if not self.is_linear:
            if self.thermal_diffusivity is not None:
                raise FieldProblem("thermal_diffusivity", "a material with a law gives conductivity and heat_capacity "
                                                          "alone: its thermal diffusivity follows from its state")
            for key, curve in self.curves().items():
                if curve.variable == "water_content" and not curve.constant and not self.has_moisture:
                    raise FieldProblem(key, "a law over water content needs the moisture keys (moisture_diffusivity "
                                            "and thermal_moisture_diffusivity); heat alone has no water content")
        return self

    @property
    def has_moisture(self) -> bool:
        return self.moisture_diffusivity is not None

    def as_numbers(self) -> Material:
        """Linear ground's material with every property a number: itself, or, where a law
        is constant (a two-zone soil whose dry and moist agree, a flat table), its value;
        the exact solutions of linear ground read numbers."""
        given = self._given()
        if not self.is_linear or all(isinstance(v, (int, float)) for v in given.values()):
            return self
        return self.model_copy(update={k: self.value_at(k, 0.0) for k in given})

    def _given(self) -> dict:
        keys = ("conductivity", "heat_capacity") + (MOISTURE_KEYS if self.has_moisture else ())
        return {k: getattr(self, k) for k in keys if getattr(self, k) is not None}

    @property
    def is_linear(self) -> bool:
        """Whether every property is a number (or a law that is one: a constant table)."""
        return all(c.constant for c in self.curves().values())

    def curves(self) -> dict:
        """Each property's ``laws.Curve`` by key (a number is a constant one)."""
        return {k: laws.curve_of(v, k) for k, v in self._given().items()}

    def largest_diffusivities(self) -> tuple[float, float]:
        """The largest thermal (k / C) and moisture diffusivity any state reaches, m^2/s (0 for
        heat alone): what sets the explicit limit before a run."""
        if self.is_linear:
            return self.thermal_diffusivity or self.value_at("conductivity", 0.0) / self.value_at(
                "heat_capacity", 0.0), float(self.value_at("moisture_diffusivity", 0.0)) if self.has_moisture else 0.0
        c = self.curves()
        moisture = float(np.max(c["moisture_diffusivity"].values)) if self.has_moisture else 0.0
        return float(np.max(c["conductivity"].values) / np.min(c["heat_capacity"].values)), moisture

    def value_at(self, key: str, water_content: float | None, rise: float = 0.0) -> float:
        """The property ``key`` at a state (a number as it is, a law evaluated)."""
        v = getattr(self, key)
        if isinstance(v, (int, float)):
            return float(v)
        curve = self.curves()[key]
        return float(curve(rise if curve.variable == "temperature_rise" else (water_content or 0.0)))


class Initial(ThermalInitial):
    """The initial state: a temperature, and a water content where the ground has moisture."""

    moisture: Fraction | None = Field(None, description="initial volumetric water content; with the materials' "
                                                        "moisture keys, absent for heat alone")

    omitted = frozenset({"moisture"})


# -- shapes ----------------------------------------------------------------------------------

def _ordered(pair, where: str, words: str):
    if not pair[0] < pair[1]:
        raise FieldProblem(where, f"{words} must increase: [{shown(pair[0])}, {shown(pair[1])}]")


class Interval(Model):
    """The stretch a <= x <= b of a line."""

    x: tuple[Position, Position] = Field(description="[a, b], m")

    @model_validator(mode="after")
    def _increasing(self):
        _ordered(self.x, "x", "the interval's ends")
        return self

    def contains(self, x, y):
        return (x >= self.x[0]) & (x <= self.x[1])


class Layer(Model):
    """Depths top <= depth <= bottom below the surface (down without end where no bottom)."""

    top: Position = Field(0.0, ge=0.0, description="m below the surface; absent: the surface")
    bottom: Position | None = Field(None, description="m below the surface; absent: the layer reaches down "
                                                      "without end")

    @model_validator(mode="after")
    def _increasing(self):
        if self.bottom is not None:
            _ordered((self.top, self.bottom), "bottom", "the layer's top and bottom depths")
        return self

    def contains(self, x, y):
        depth = -y
        return (depth >= self.top) & (depth <= (math.inf if self.bottom is None else self.bottom))


class Rectangle(Model):
    """a <= x <= b at depths c <= depth <= d."""

    x: tuple[Position, Position] = Field(description="[a, b], m across the soil")
    depth: tuple[Position, Position] = Field(description="[c, d], m below the surface")

    @model_validator(mode="after")
    def _increasing(self):
        _ordered(self.x, "x", "the rectangle's sides")
        _ordered(self.depth, "depth", "the rectangle's depths")
        return self

    def contains(self, x, y):
        return (x >= self.x[0]) & (x <= self.x[1]) & (-y >= self.depth[0]) & (-y <= self.depth[1])


def _ring(x, y, x0, y0, inner, outer):
    r = np.hypot(x - x0, y - y0)
    return (r >= inner) & (r <= outer)


class CentredAnnulus(Model):
    """inner <= r <= outer about the source's centre."""

    inner: Annotated[float, Field(strict=True, ge=0.0, le=1e6)] = Field(description="m")
    outer: Length = Field(description="m")

    @model_validator(mode="after")
    def _increasing(self):
        _ordered((self.inner, self.outer), "outer", "the annulus's radii")
        return self

    @property
    def centre(self) -> tuple[float, float]:
        return 0.0, 0.0

    def contains(self, x, y):
        return _ring(x, y, *self.centre, self.inner, self.outer)


class CentredDisk(Model):
    """r <= radius about the source's centre."""

    radius: Length = Field(description="m")

    @property
    def centre(self) -> tuple[float, float]:
        return 0.0, 0.0

    def contains(self, x, y):
        return _ring(x, y, *self.centre, 0.0, self.radius)


class _Placed(Model):
    """A centre given by its position across the soil and its depth."""

    x: Position = Field(description="m, the centre across the soil")
    depth: Position = Field(description="m, the centre below the surface")

    @property
    def centre(self) -> tuple[float, float]:
        return self.x, -self.depth


class Annulus(_Placed, CentredAnnulus):
    """inner <= r <= outer about (x, -depth)."""


class Disk(_Placed, CentredDisk):
    """r <= radius about (x, -depth)."""


class Region(Model):
    """One named material filling one shape: exactly one of the scene's shape keys."""

    material: MaterialName = Field(description="the name of one of `materials`")
    shapes: ClassVar[tuple[str, ...]]

    @model_validator(mode="before")
    @classmethod
    def _one_shape(cls, data):
        if isinstance(data, dict) and not set(data) - {"material", *cls.shapes}:  # else: the unknown key first
            given = [k for k in cls.shapes if data.get(k) is not None]
            if len(given) != 1:
                raise FieldProblem("material" if given else cls.shapes[0],
                                   f"a region fills exactly one shape, one of {', '.join(cls.shapes)}"
                                   + (f" (got {', '.join(given)})" if given else " (got none)"))
        return data

    @property
    def shape(self):
        return next(getattr(self, k) for k in self.shapes if getattr(self, k) is not None)


class BuriedRegion(Region):
    layer: Layer | None = Field(None, description="depths {top, bottom}, m below the surface")
    rectangle: Rectangle | None = Field(None, description="{x: [a, b], depth: [c, d]}, m")
    annulus: Annulus | None = Field(None, description="{x, depth, inner, outer}, m")
    disk: Disk | None = Field(None, description="{x, depth, radius}, m")

    shapes = ("layer", "rectangle", "annulus", "disk")
    omitted = frozenset(shapes)


class CylinderRegion(Region):
    annulus: CentredAnnulus | None = Field(None, description="{inner, outer}, m about the source's centre")
    disk: CentredDisk | None = Field(None, description="{radius}, m about the source's centre")

    shapes = ("annulus", "disk")
    omitted = frozenset(shapes)


class RodRegion(Region):
    interval: Interval | None = Field(None, description="{x: [a, b]}, m")

    shapes = ("interval",)
    omitted = frozenset(shapes)


# -- a scene's ground ------------------------------------------------------------------------


class Ground:
    """The checks and the map of a scene whose model has ``material``, ``materials``,
    ``regions`` and ``initial`` (a mixin of the scene classes)."""

    def ground_problems(self):
        """Refuse (FieldProblem) names that do not match, materials no region fills, regions
        whose materials lack the heat capacity an interface needs, and moisture that the
        materials and the initial state do not agree on."""
        names = list(self.materials)
        for k, region in enumerate(self.regions):
            if region.material not in self.materials:
                known = f"one of {', '.join(names)}" if names else "named in `materials`, which names none"
                raise FieldProblem(f"regions.{k}.material", f"{region.material!r} is not a material: it must be {known}")
        used = {r.material for r in self.regions}
        for name in names:
            if name not in used:
                raise FieldProblem(f"materials.{name}", "no region is filled with it: name it in a region, or remove it")
        if self.regions:
            for where, m in self._every_material():
                if not m.has_capacity:
                    raise FieldProblem(f"{where}.heat_capacity", (
                        "with regions, every material gives conductivity and heat_capacity: across an interface the "
                        "heat flux k grad T is continuous, and a thermal diffusivity alone does not say k"))
        moist = self.material.has_moisture
        initial = getattr(self.initial, "moisture", None)  # a heat-only scene's initial state has none
        for where, m in self._every_material():
            if m.has_moisture != moist:
                raise FieldProblem(f"{where}.moisture_diffusivity", (
                    "every material has moisture keys or none does: "
                    + ("material has them" if moist else "material has none (heat alone)")))
        if moist and initial is None:
            raise FieldProblem("initial.moisture", "the materials have moisture keys, so the initial water content is "
                                                   "needed")
        if not moist and initial is not None:
            raise FieldProblem("initial.moisture", "the materials have no moisture keys (heat alone): remove it, or "
                                                   "give each material moisture_diffusivity and "
                                                   "thermal_moisture_diffusivity")

    def _every_material(self):
        yield "material", self.material
        for name, m in self.materials.items():
            yield f"materials.{name}", m

    @property
    def has_moisture(self) -> bool:
        return self.material.has_moisture

    def material_index(self, x, y) -> np.ndarray:
        """Which material holds each point (0: ``material``, k: the k-th of ``materials``),
        by its position, later regions winning."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        index = np.zeros(x.shape, dtype=np.int64)
        number = {name: k + 1 for k, name in enumerate(self.materials)}
        for region in self.regions:
            index[region.shape.contains(x, y)] = number[region.material]
        return index

    def material_list(self) -> list[Material]:
        return [self.material, *self.materials.values()]
