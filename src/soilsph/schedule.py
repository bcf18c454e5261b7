"""Piecewise-constant loads: a strength that steps at given times, optionally repeated.

Shared by the engine (which lands its steps on the change points, or superposes one
response per step) and the exact solutions (Duhamel's sum over the same steps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Schedule:
    """``strengths[i]`` from ``starts[i]`` on (``starts[0]`` = 0, increasing), repeated every
    ``period`` when one is given (then every start lies before it)."""

    starts: tuple[float, ...]
    strengths: tuple[float, ...]
    period: float | None = None

    @classmethod
    def constant(cls, strength: float) -> "Schedule":
        return cls((0.0,), (float(strength),))

    def _pieces(self, until: float) -> tuple[np.ndarray, np.ndarray]:
        starts = np.asarray(self.starts, dtype=float)
        values = np.asarray(self.strengths, dtype=float)
        if self.period is not None:
            cycles = int(math.floor(until / self.period)) + 1
            starts = (starts[None, :] + self.period * np.arange(cycles)[:, None]).ravel()
            values = np.tile(values, cycles)
        keep = starts <= until
        return starts[keep], values[keep]

    def jumps(self, until: float) -> tuple[np.ndarray, np.ndarray]:
        """(times, jumps) of the strength in [0, until], from zero before t = 0."""
        starts, values = self._pieces(until)
        jumps = np.diff(np.concatenate([[0.0], values]))
        nonzero = jumps != 0.0
        return starts[nonzero], jumps[nonzero]

    def change_points(self, after: float, before: float) -> np.ndarray:
        """Times in (after, before) where the strength changes."""
        times, _ = self.jumps(before)
        return times[(times > after) & (times < before)]

    def at(self, t: float) -> float:
        """The strength on the piece that starts at or before t."""
        if self.period is not None:
            t = math.fmod(t, self.period)
        i = int(np.searchsorted(np.asarray(self.starts), t, side="right")) - 1
        return float(self.strengths[max(i, 0)])

    @property
    def largest(self) -> float:
        return float(max(self.strengths))

    @property
    def is_constant(self) -> bool:
        return len(set(self.strengths)) == 1
