"""Every quantity the engine writes, declared once: dims, units and meaning.

The NetCDF attributes are taken from here (never retyped elsewhere), so a
variable's unit and description live in exactly one place.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Variable:
    dims: tuple[str, ...]
    units: str
    long_name: str
    standard_name: str | None = None

    def attrs(self) -> dict[str, str]:
        out = {"units": self.units, "long_name": self.long_name}
        if self.standard_name:
            out["standard_name"] = self.standard_name
        return out


VARIABLES: dict[str, Variable] = {
    "time": Variable(("time",), "s", "time since the source was switched on", "time"),
    "x": Variable(("particle",), "m", "particle x position", "projection_x_coordinate"),
    "y": Variable(("particle",), "m", "particle y position", "projection_y_coordinate"),
    "r": Variable(("particle",), "m", "distance from the source centre"),
    "volume": Variable(("particle",), "m2", "particle volume: its share of the plane (area per unit depth)"),
    "volume_line": Variable(("particle",), "m", "particle volume: its share of the line (length)"),
    "source_fraction": Variable(("particle",), "1", "fraction of the particle's source term that is switched on"),
    "temperature": Variable(("time", "particle"), "degC", "soil temperature, T0 + theta", "soil_temperature"),
    "moisture": Variable(("time", "particle"), "1", "volumetric water content, initial + w"),
    "moisture_inadmissible": Variable(
        ("time", "particle"), "1", "1 where the volumetric water content lies outside [0, 1]"
    ),
}


def attrs(name: str) -> dict[str, str]:
    return VARIABLES[name].attrs()


def dims(name: str) -> tuple[str, ...]:
    return VARIABLES[name].dims
