"""Input shapers (ZV, ZVD, EI) on the model's own swing periods, updated as the hook hoists.

A shaper convolves a command with a few impulses spaced by fractions of the swing period
``T``, so that the swing each impulse starts is cancelled by the others (Singer and Seering's
zero-vibration conditions; ``damping`` is the swing's damping ratio, 0 for the model's
lossless swing). With ``T`` from :func:`crane_dynamics.modes` at the hook's height the shaper
follows the pendulum as its falls shorten: :class:`SwingPeriods` tabulates the period over
the crane's reachable heights and :class:`Shaper` evaluates the convolution online, each
delay taken with the period now.

- ZV: two impulses, ``[1, K] / (1 + K)`` at ``0, T/2``; no residual at the design period.
- ZVD: three, ``[1, 2K, K^2] / (1 + K)^2`` at ``0, T/2, T``; also zero slope in the period
  (robust to a period a few percent off).
- EI: three, ``[(1 + V)/4, (1 - V)/2, (1 + V)/4]`` at ``0, T/2, T`` (undamped form): the
  residual at the design period is ``V`` (default 5 %) and stays below it over a wider band.

Each impulse sequence sums to 1 and has positive impulses, so a shaped speed command reaches
the same speed, moves the same distance (at a constant period), and never asks for more
acceleration than the command it shapes.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from crane_dynamics.errors import ConfigError
from crane_dynamics.model.config import Crane
from crane_dynamics.model.simulator import Simulator

KINDS = ("zv", "zvd", "ei")


@dataclass(frozen=True)
class Impulses:
    """A shaper's impulses: ``amplitudes`` (sum 1) at ``delays`` given as fractions of the
    swing period (the period's damped value for a damped swing)."""

    kind: str
    amplitudes: np.ndarray
    fractions: np.ndarray

    def times(self, period: float) -> np.ndarray:
        """The impulses' delays (s) for a swing of ``period`` (s)."""
        return self.fractions * period

    def duration(self, period: float) -> float:
        return float(self.fractions[-1] * period)

    def residual(self, period_ratio: float, damping: float = 0.0) -> float:
        """The residual swing, as a fraction of the unshaped one, when the real period is
        ``period_ratio`` times the design period (Singer and Seering's vibration ratio)."""
        # Fractions are of the (damped) design period: the real swing turns 2 pi / ratio per
        # design period, and decays at damping x its natural frequency.
        wd = 2.0 * math.pi / period_ratio
        decay = damping * wd / math.sqrt(1.0 - damping**2)
        c = float(
            np.sum(self.amplitudes * np.exp(decay * self.fractions) * np.cos(wd * self.fractions))
        )
        s = float(
            np.sum(self.amplitudes * np.exp(decay * self.fractions) * np.sin(wd * self.fractions))
        )
        return math.hypot(c, s) * math.exp(-decay * float(self.fractions[-1]))


def _k(damping: float) -> float:
    if not 0.0 <= damping < 1.0:
        raise ConfigError("damping", damping, "must be in [0, 1)")
    return math.exp(-damping * math.pi / math.sqrt(1.0 - damping**2))


def zv(damping: float = 0.0) -> Impulses:
    k = _k(damping)
    return Impulses("zv", np.array([1.0, k]) / (1.0 + k), np.array([0.0, 0.5]))


def zvd(damping: float = 0.0) -> Impulses:
    k = _k(damping)
    return Impulses(
        "zvd", np.array([1.0, 2.0 * k, k * k]) / (1.0 + k) ** 2, np.array([0.0, 0.5, 1.0])
    )


def ei(damping: float = 0.0, tolerance: float = 0.05) -> Impulses:
    """The extra-insensitive shaper for a residual ``tolerance`` (V) at the design period
    (the undamped closed form; ``damping`` must be 0)."""
    if damping != 0.0:
        raise ConfigError("damping", damping, "the EI shaper here is the undamped form: use 0")
    v = float(tolerance)
    if not 0.0 < v < 1.0:
        raise ConfigError("tolerance", tolerance, "must be in (0, 1)")
    return Impulses(
        "ei",
        np.array([(1.0 + v) / 4.0, (1.0 - v) / 2.0, (1.0 + v) / 4.0]),
        np.array([0.0, 0.5, 1.0]),
    )


def shaper(kind: str, damping: float = 0.0) -> Impulses:
    """The impulses of a shaper by name: ``zv``, ``zvd`` or ``ei``."""
    if kind == "zv":
        return zv(damping)
    if kind == "zvd":
        return zvd(damping)
    if kind == "ei":
        return ei(damping)
    raise ConfigError("shaper", kind, f"must be one of {', '.join(KINDS)}")


class SwingPeriods:
    """The block's swing period over its hook heights, from :func:`crane_dynamics.modes` at
    ``points`` heights across the reachable range (or the given ``heights``), interpolated by
    a cubic spline (the period goes as the square root of the falls' length, smooth).

    ``crane`` is a Crane (its rope as reeved at its start) or a Simulator (its own rope).
    ``label``: the mode, "x swing" (along the trolley's travel) or "y swing".
    """

    def __init__(
        self,
        crane: Crane | Simulator,
        heights: Any = None,
        points: int = 12,
        label: str = "x swing",
    ):
        sim = crane if isinstance(crane, Simulator) else Simulator(crane, track_equilibrium=False)
        if heights is None:
            low, high = sim.reachable_heights()
            heights = np.linspace(low, high, points)
        self.heights = np.sort(np.asarray(heights, dtype=float))
        if self.heights.size < 2:
            raise ConfigError("heights", heights, "give at least two heights")
        self.label = label
        self.periods = np.array([sim.modes(float(z)).period(label) for z in self.heights])
        from scipy.interpolate import CubicSpline  # (0.7 s to import: only where used)

        self._spline = CubicSpline(self.heights, self.periods)

    def __call__(self, hook_height: float) -> float:
        """The period (s) at the centroid height ``hook_height`` (m; clamped to the table)."""
        z = min(max(float(hook_height), self.heights[0]), self.heights[-1])
        return float(self._spline(z))


class Shaper:
    """An online shaper of one command: ``shaped = shaper(t, command, period)``.

    Each call records the command and the swing ``period`` (s) at time ``t`` (s, increasing)
    and returns the convolution of the command history (piecewise linear between the calls)
    with the impulses. An impulse's delay is where the swing's phase, the integral of
    dt / period, is its fraction of a turn behind now: with a constant period, that fraction of
    the period; as the hook hoists, the time the pendulum really took for it. Before the
    first call the command is taken as ``initial`` and the period as the first one.
    """

    def __init__(self, impulses: Impulses | str = "zvd", initial: float = 0.0):
        self.impulses = shaper(impulses) if isinstance(impulses, str) else impulses
        self.initial = float(initial)
        self._times: deque[float] = deque()
        self._values: deque[float] = deque()
        self._phase: deque[float] = deque()  # turns of the swing at each record
        self._first_period = 1.0
        self._last_inverse = 1.0

    def value_at(self, t: float) -> float:
        """The recorded command at time ``t`` (linear between records)."""
        if not self._times or t <= self._times[0]:
            return self.initial if not self._times or t < self._times[0] else self._values[0]
        if t >= self._times[-1]:
            return self._values[-1]
        return float(np.interp(t, self._times, self._values))

    def __call__(self, t: float, command: float, period: float) -> float:
        t, command, period = float(t), float(command), float(period)
        if not (math.isfinite(period) and period > 0.0):
            raise ConfigError("period", period, "must be a positive number of seconds")
        if self._times and t < self._times[-1]:
            raise ConfigError("t", t, f"must not go back (last {self._times[-1]})")
        if not self._times:
            # The command before the first call: ``initial`` up to now.
            self._times.append(t)
            self._values.append(self.initial)
            self._phase.append(0.0)
            self._first_period = period
        else:
            # The phase over the last interval at the mean of its two periods.
            last = self._times[-1]
            self._phase.append(
                self._phase[-1] + (t - last) * 0.5 * (1 / period + self._last_inverse)
            )
        self._last_inverse = 1.0 / period
        self._times.append(t)
        self._values.append(command)
        if len(self._phase) < len(self._times):
            self._phase.append(self._phase[-1])
        now = self._phase[-1]
        shaped = 0.0
        for amplitude, fraction in zip(self.impulses.amplitudes, self.impulses.fractions):
            shaped += amplitude * self.value_at(self._time_at_phase(now - fraction))
        # Keep what the longest delay (at twice this period) can still reach.
        horizon = t - 2.0 * self.impulses.duration(period)
        while len(self._times) > 2 and self._times[1] < horizon:
            self._times.popleft()
            self._values.popleft()
            self._phase.popleft()
        return float(shaped)

    def _time_at_phase(self, phase: float) -> float:
        """When the swing's phase was ``phase`` turns (before the records: at the first
        period)."""
        if phase >= self._phase[-1]:
            return self._times[-1]
        if phase <= self._phase[0]:
            return self._times[0] - (self._phase[0] - phase) * self._first_period
        return float(np.interp(phase, self._phase, self._times))

    def settled(self, t: float, period: float) -> bool:
        """Whether the shaped command has reached the last recorded command (the last
        change is older than the shaper's duration)."""
        last = self._values[-1] if self._values else self.initial
        start = t - self.impulses.duration(period)
        changes = [time for time, v in zip(self._times, self._values) if v != last]
        return not changes or changes[-1] <= start
