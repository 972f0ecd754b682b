"""How an outer step ``dt`` is integrated: the RATTLE step alone, or sized for an accuracy.

A caller (the node at 50 Hz, a scenario at 0.05 s) chooses ``dt`` for its own reasons; the
motion's accuracy at that ``dt`` is this module's. :class:`Integrator` advances a
:class:`~crane_dynamics.model.simulator.Simulator`'s record by one outer step in one of
:data:`INTEGRATORS`:

- ``rattle``: one RATTLE step of ``dt`` (:func:`~crane_dynamics.model.dynamics.rattle_step`),
  second order, no estimate (the step alone, for speed studies and bit-for-bit comparisons
  with recordings made with it);
- ``substeps``: ``n`` RATTLE steps of ``dt / n``;
- ``suzuki``: ``n`` times Suzuki's fourth-order five-stage composition of the RATTLE step
  (stages ``p, p, 1 - 4p, p, p`` of ``dt / n``, ``p = 1 / (4 - 4^(1/3))``; the middle one runs
  backward in time);
- ``auto`` (the default): ``suzuki`` with lossless sheaves on the inextensible rope, else
  ``substeps`` (docs/model.md, "The integrator": with the friction law the composition loses
  its order, and the elastic rope's step is first order in the bounce's damping).

Inside an outer step the drive's speeds (drum, trolley, bridge) run linearly from their
values at its start to the ones the drive's limits allow at its end, as the single step's
trapezoidal angles do; a braking drum ramps down at the brake's deceleration; a prescribed hook
height follows the cubic through its start and end heights and rates. A stage that runs
backward cannot go through the step's rate limiters (they take the step's sign), so each
composition stage gets its speeds prescribed (the model's acceleration limits are set, for
the call, to infinities of the stage's sign, which let any request through; the compiled
loop restores them); a trolley that moves makes that outer step ``substeps``.

**The estimate.** Every sized step also takes a companion from the same start: one RATTLE
step of ``dt``, or ``m = n // 2`` substeps from ``n = 4`` on where the fastest mode's
``omega dt`` exceeds 0.5 (:func:`companion_count`). Its
difference from the result, in the hook position (m) and the orientation (rad), measures the
companion's local error; the result's is that times the ratio of the two methods' errors:
``1 / ((n / m)^q - 1)`` for ``n`` substeps of order ``q`` (2; 1 on the elastic rope), and for the composition the ratio of the two frequency
errors of a harmonic oscillator at the fastest mode's ``omega dt`` (:func:`phase_error`;
lossless sheaves) over ``n^2``, or ``1 / n^2`` (friction: measured). Times :data:`SAFETY`, the per-step
estimates are summed over the run from :data:`RESOLUTION` (the phase errors of the block's
oscillations add up, step after step): :attr:`Integrator.position_bound` and
:attr:`Integrator.orientation_bound` are what the states report. ``n`` is chosen for the next step from this one's estimate so that
the sum stays within ``accuracy`` over ``horizon`` seconds, and never below what the fastest
mode (:func:`~crane_dynamics.model.modes.simulator_modes`, at the current height) needs.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from crane_dynamics.errors import ConfigError, CraneFault, DrumLimitFault
from crane_dynamics.model.composition import sized_step
from crane_dynamics.model.jit_cache import direct_entry
from crane_dynamics.model.layout import (
    COM,
    COMPLIANCE,
    DRUM_SPEED_NOW,
    EFFICIENCY,
    TROLLEY_SPEED,
    T,
)

if TYPE_CHECKING:
    from crane_dynamics.model.simulator import Simulator

RATTLE = "rattle"
SUBSTEPS = "substeps"
SUZUKI = "suzuki"
AUTO = "auto"
INTEGRATORS = (AUTO, RATTLE, SUBSTEPS, SUZUKI)
DEFAULT_INTEGRATOR = AUTO
DEFAULT_ACCURACY = 1e-4  # m of hook position ...
DEFAULT_HORIZON = 60.0  # ... over this many seconds of simulated time

SUZUKI_P = 1.0 / (4.0 - 4.0 ** (1.0 / 3.0))
SUZUKI_STAGES = (SUZUKI_P, SUZUKI_P, 1.0 - 4.0 * SUZUKI_P, SUZUKI_P, SUZUKI_P)
SAFETY = 2.5  # the estimate's margin over the ratio model (bench/bench_accuracy.py)
MAX_STEPS = 100  # internal steps of one outer step at most; beyond, the estimate says so
# The largest omega h of the fastest mode per internal step (a substep's or a composition's):
# the RATTLE step's frequency error there is 1 % (x^2 / 24), the composition's 8e-4.
SUBSTEP_REACH = 0.5
SUZUKI_REACH = 1.0
# The elastic rope's step damps the bounce by (omega h)^2 / 2 of its energy a step (first
# order): at omega h = 0.04 an emergency stop's dynamic factor is within 1 % of DF - 1 of the
# converged one (bench/bench_accuracy.py: 0.7 % at h = 2.5 ms, 6.9 % at 5 ms, omega 21 rad/s).
ELASTIC_REACH = 0.04
RATE_TIME = 5.0  # s: the sizing follows the estimate's rate averaged over about this long
SPIKE = 10.0
# The bounds start at the motion's resolution (m, rad), not 0: the step's tolerances (the rope
# length's 1e-10 m, its Newton's) leave differences of 2e-8 m at most between any two step
# sizes of the same motion (the lossless hoist, which no oscillation's phase error reaches).
RESOLUTION = 1e-7
MODES_SPACING = 2.0  # m of hook height between the fastest mode's evaluations


def check_integrator(name: Any, accuracy: Any, horizon: Any) -> tuple[str, float, float]:
    """The checked options (ConfigError naming the one that is wrong)."""
    if name not in INTEGRATORS:
        raise ConfigError("integrator", name, f"must be one of {', '.join(INTEGRATORS)}")
    values = []
    for field, value in (("accuracy", accuracy), ("horizon", horizon)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(field, value, "must be a positive number")
        number = float(value)
        if not (number > 0.0 and math.isfinite(number)):
            raise ConfigError(field, value, "must be a positive number")
        values.append(number)
    return str(name), values[0], values[1]


def verlet_matrix(x: float) -> np.ndarray:
    """The RATTLE (velocity Verlet) step of ``q'' = -q`` with step ``x``: (q, p) -> (q, p)."""
    kick = np.array([[1.0, 0.0], [-0.5 * x, 1.0]])
    drift = np.array([[1.0, x], [0.0, 1.0]])
    return kick @ drift @ kick


def phase_error(stages: tuple[float, ...], x: float) -> float:
    """The relative frequency error of ``stages`` (fractions of one step) on a harmonic
    oscillator at ``x = omega h``: the step's phase over x, less one (inf: unstable)."""
    m = np.eye(2)
    for c in stages:
        m = verlet_matrix(c * x) @ m
    half_trace = 0.5 * float(np.trace(m))
    if not abs(half_trace) < 1.0:
        return math.inf
    return math.acos(half_trace) / x - 1.0


def companion_count(method: str, count: int, reach: float) -> int:
    """The companion's substeps: one step of dt, or, from four substeps on where the fastest
    mode's ``reach = omega dt`` is beyond :data:`SUBSTEP_REACH`, half as many (a step of dt
    there is outside the range where its error is its leading term: the elastic rope's bounce
    at 0.05 s, omega dt = 1)."""
    if method == SUZUKI or count < 4 or reach <= SUBSTEP_REACH:
        return 1
    return count // 2


class Integrator:
    """One simulator's outer steps (see the module docstring)."""

    def __init__(self, sim: Simulator, name: str, accuracy: float, horizon: float):
        self.sim = sim
        self.name = name
        self.accuracy = accuracy
        self.horizon = horizon
        self.fixed: int | None = None  # a count that overrides the sizing (benchmarks)
        self.refresh()
        self.reset()

    def refresh(self) -> None:
        """Take the simulator's model (after a reset or a load change)."""
        sim = self.sim
        body = sim._model_views.body
        self.elastic = bool(body[COMPLIANCE] > 0.0)
        self.lossless = bool(body[EFFICIENCY] >= 1.0)
        name = self.name
        if name == AUTO:
            name = SUZUKI if self.lossless and not self.elastic else SUBSTEPS
        if name == SUZUKI and self.elastic:
            raise ConfigError(
                "integrator",
                SUZUKI,
                "the composition needs the inextensible rope (the elastic rope's step cannot "
                "run backward): use substeps",
            )
        self.method = name
        self.order = 1 if self.elastic else 2
        self._ratios: dict[tuple[str, int, float, float], float] = {}
        self.scratch = np.empty((2, sim._record_size))
        self.companion = np.empty(sim._record_size)
        self.peaks = np.empty(sim._n)
        self.kernel: Any = sized_step
        self._stage_arrays: dict[tuple[str, int], np.ndarray] = {}
        self._plans: dict[tuple[str, int, float, float], tuple[Any, ...]] = {}
        self._fastest: dict[int, float] = {}
        self._last_fastest = 0.0
        self._leasts: dict[tuple[float, float, str], int] = {}

    def reset(self) -> None:
        """A new run: the bounds start at the resolution, the count from the modes (of the
        rope as this reset reeves it)."""
        self._fastest.clear()
        self.position_bound = RESOLUTION
        self.orientation_bound = RESOLUTION
        self.steps = 0
        self.step_peaks: np.ndarray | None = None
        self.count: int | None = None  # n: substeps or compositions per outer step
        self.rate = 0.0  # the estimate's recent rate (m per s of simulated time)
        self.elapsed = 0.0  # s of simulated time since the reset

    # ---------------------------------------------------------------- sizing

    def fastest_frequency(self) -> float:
        """The fastest mode's frequency (rad/s) at about the current hook height."""
        sim = self.sim
        # Binned by the centre of mass's height (a float read; the centroid's costs a few us).
        key = int(round(float(sim._record[COM + 2]) / MODES_SPACING))
        cached = self._fastest.get(key)
        if cached is None:
            cached = self._last_fastest
            # At the bin's height; where the block cannot hang there (near a drum limit), at
            # the current drum angle; where neither has an equilibrium, the last one found.
            for at in (key * MODES_SPACING, None):
                try:
                    frequencies = sim.modes(at).frequencies
                except CraneFault:
                    continue
                finite = frequencies[np.isfinite(frequencies)]
                cached = float(finite.max()) if finite.size else 0.0
                break
            self._fastest[key] = self._last_fastest = cached
        return cached

    def accuracy_met(self) -> bool:
        """Whether the bound so far is within the accuracy (per horizon, past the horizon)."""
        return self.position_bound <= self.accuracy * max(1.0, self.elapsed / self.horizon)

    def _least(self, dt: float, omega: float, method: str) -> int:
        reach = SUZUKI_REACH if method == SUZUKI else SUBSTEP_REACH
        if self.elastic:
            reach = ELASTIC_REACH
        least = max(1, math.ceil(omega * dt / reach))
        if method == SUBSTEPS:
            least = max(2, least)  # the companion is then a different step
        return min(least, MAX_STEPS)

    def _ratio(self, method: str, count: int, omega: float, dt: float) -> float:
        """The result's error over the companion's difference from it."""
        key = (method, count, omega, dt)
        ratio = self._ratios.get(key)
        if ratio is None:
            ratio = self._ratios[key] = self._ratio_of(method, count, omega, dt)
        return ratio

    def _ratio_of(self, method: str, count: int, omega: float, dt: float) -> float:
        if method == SUBSTEPS:
            companion = companion_count(method, count, omega * dt)
            return 1.0 / ((count / companion) ** self.order - 1.0)
        if not self.lossless:
            return 1.0 / (count * count)
        # Lossless: the ratio of the harmonic oscillator's frequency errors at the fastest
        # mode, for one composition; more of them, as the square of their count only (the
        # early transient's errors, measured, fall more slowly than the phase's fourth power).
        x = omega * dt
        single = phase_error((1.0,), x)
        composed = phase_error(SUZUKI_STAGES, x)
        if not math.isfinite(single) or not math.isfinite(composed):
            return 1.0
        return abs(composed) / max(abs(single - composed), 1e-300) / (count * count)

    # ---------------------------------------------------------------- stepping

    def _stages(self, method: str, count: int) -> np.ndarray:
        key = (method, count)
        stages = self._stage_arrays.get(key)
        if stages is None:
            if method == SUZUKI:
                fractions = [c / count for _ in range(count) for c in SUZUKI_STAGES]
            else:
                fractions = [1.0 / count] * count
            stages = self._stage_arrays[key] = np.array(fractions)
        return stages

    def advance(
        self,
        hoist_mode: float,
        drum_speed: float,
        dt: float,
        trolley_speed: float,
        bridge_speed: float,
    ) -> np.ndarray:
        """One outer step from the simulator's record; returns the new record (the simulator
        commits it). Raises a CraneFault on a fault, keeping the last good state."""
        sim = self.sim
        old = sim._record
        method = self.method
        if method == SUZUKI and (trolley_speed != 0.0 or old[TROLLEY_SPEED] != 0.0):
            method = SUBSTEPS  # a backward stage cannot move the trolley (module docstring)
        omega = self.fastest_frequency()
        key = (dt, omega, method)
        least = self._leasts.get(key)
        if least is None:
            least = self._leasts[key] = self._least(dt, omega, method)
        count = least if self.count is None else max(least, self.count)
        if self.fixed is not None:
            count = self.fixed
        plan_key = (method, count, omega, dt)
        plan = self._plans.get(plan_key)
        if plan is None:
            # The stages, the companion's, and the estimate's factor (the ratio of the two
            # methods' errors, with the margin), once per count and mode.
            plan = self._plans[plan_key] = (
                self._stages(method, count),
                self._stages(SUBSTEPS, companion_count(method, count, omega * dt)),
                1.0 if method == SUZUKI else 0.0,
                SAFETY * self._ratio(method, count, omega, dt),
            )
        stages, companion, prescribed, ratio = plan
        record = np.empty(sim._record_size)
        arguments = (
            sim._model,
            sim._n,
            sim._d,
            old,
            record,
            self.companion,
            self.scratch,
            sim._command,
            sim._work,
            stages,
            companion,
            hoist_mode,
            drum_speed,
            dt,
            trolley_speed,
            bridge_speed,
            prescribed,
            1.0 if sim.brake_engaged else 0.0,
            self.peaks,
        )
        kernel = self.kernel
        status, where, value, companion_status, position, angle = kernel(*arguments)
        if kernel is sized_step:
            self.kernel = direct_entry(sized_step, *arguments)
        if status:
            sim._raise_fault(status, where, value, float(old[T] + dt), sim.state)
        if hoist_mode:
            speed = record[DRUM_SPEED_NOW]
            if abs(speed) > sim.max_drum_speed * (1.0 + 1e-9):
                raise DrumLimitFault(
                    f"hoist-height drive needs the drum at {speed:.3f} rad/s at t = "
                    f"{old[T] + dt:.4f} s, beyond its limit {sim.max_drum_speed:.3f} rad/s",
                    sim.state,
                )
        # A companion that failed where the sized step did not: no estimate (inf).
        position *= ratio
        angle *= ratio
        self.position_bound += position
        self.orientation_bound += angle
        self.steps = stages.shape[0]
        self.step_peaks = self.peaks.copy()
        self._size_next(method, count, least, position / dt, dt)
        return record

    def _size_next(self, method: str, count: int, least: int, rate: float, dt: float) -> None:
        """The count for the next step, from this step's estimate (``rate``: m per s of
        simulated time): the bound so far plus the recent rate over what is left of the
        horizon (at least RATE_TIME seconds) is to stay within the accuracy (past the
        horizon, within the accuracy per horizon)."""
        order = 2 if method == SUZUKI else self.order  # as the estimate falls (_ratio_of)
        self.elapsed += dt
        if not math.isfinite(rate):
            self.count = min(MAX_STEPS, 2 * count)
            return
        # Smoothed over RATE_TIME seconds (the estimate of the last RATE_TIME seconds over
        # their length): it swings with the block's oscillations. One step's jump (the
        # friction's turn as the drum starts or stops, a release) is no rate: each step counts
        # for at most SPIKE times the accuracy's rate, which a lasting rate still exceeds.
        capped = min(rate, SPIKE * self.accuracy / self.horizon)
        self.rate += (capped - self.rate) * min(1.0, dt / RATE_TIME)
        allowed = self.accuracy / self.horizon
        ahead = max(self.horizon - self.elapsed, RATE_TIME)
        budget = self.accuracy * max(1.0, self.elapsed / self.horizon)
        # The rate that keeps the bound within the budget over what is left of the horizon;
        # never below half the accuracy's own rate (a budget spent is not chased).
        target = max((budget - self.position_bound) / ahead, 0.5 * allowed)
        new = count
        if self.rate > target:
            grow = min(2.0, (self.rate / target) ** (1.0 / order))
            new = min(MAX_STEPS, max(count + 1, math.ceil(count * grow)))
        elif count > least and self.rate * (count / (count - 1.0)) ** order < 0.5 * target:
            new = count - 1
        if new != count:
            # The smoothed rate as it will be at the new count (else it would take RATE_TIME
            # seconds to show the change, and the count would run away meanwhile).
            self.rate *= (count / new) ** order
        self.count = new
