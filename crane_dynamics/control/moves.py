"""Trolley moves and their residual swing: what an anti-sway controller is judged by."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from crane_dynamics.errors import ConfigError


@dataclass(frozen=True)
class TrapezoidMove:
    """A rest-to-rest move of ``distance`` (m, signed): the speed ramps at ``acceleration``
    (m/s^2) to ``speed`` (m/s), cruises and ramps down (a triangle where the distance is too
    short to reach the speed)."""

    distance: float
    speed: float
    acceleration: float

    def __post_init__(self) -> None:
        for name in ("distance", "speed", "acceleration"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ConfigError(name, value, "must be finite")
        if self.speed <= 0.0 or self.acceleration <= 0.0:
            raise ConfigError("speed", self.speed, "speed and acceleration must be positive")

    @property
    def peak(self) -> float:
        """The speed reached (m/s, unsigned)."""
        return min(self.speed, math.sqrt(abs(self.distance) * self.acceleration))

    @property
    def ramp(self) -> float:
        return self.peak / self.acceleration

    @property
    def duration(self) -> float:
        if self.distance == 0.0:
            return 0.0
        cruise = (abs(self.distance) - self.peak * self.ramp) / self.peak
        return 2.0 * self.ramp + cruise

    def velocity(self, t: float) -> float:
        """The speed command (m/s, signed) at ``t`` s from the start."""
        total = self.duration
        if t <= 0.0 or t >= total:
            return 0.0
        v = min(self.peak, self.acceleration * t, self.acceleration * (total - t))
        return math.copysign(v, self.distance)


def residual_swing(times: np.ndarray, offsets: np.ndarray, period: float, after: float) -> float:
    """The swing amplitude (m) left after time ``after`` (s): half the peak-to-peak of the
    hook's offset relative to the trolley (``offsets`` at ``times``) over the first whole
    ``period`` (s) that follows. Needs samples up to ``after + period``."""
    times = np.asarray(times, dtype=float)
    offsets = np.asarray(offsets, dtype=float)
    window = (times >= after) & (times <= after + period)
    if times[-1] < after + period or window.sum() < 4:
        raise ConfigError("times", float(times[-1]), f"must reach {after + period:.3f} s")
    part = offsets[window]
    return 0.5 * float(part.max() - part.min())
