"""How an outer step ``dt`` is integrated: the RATTLE step alone, or sized for an accuracy.

A caller (the node at 50 Hz, a scenario at 0.05 s) chooses ``dt`` for its own reasons; the
motion's accuracy at that ``dt`` is this module's. :class:`Integrator` advances a
:class:`~crane_dynamics.model.simulator.Simulator`'s record by one outer step in one of
:data:`INTEGRATORS`:

- ``rattle``: one RATTLE step of ``dt`` (:func:`~crane_dynamics.model.dynamics.rattle_step`),
  second order, no estimate: bit for bit the step every recording before the option made;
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
composition stage gets its speed prescribed (a copy of the model whose acceleration limits
let the request through); a trolley that moves makes that outer step ``substeps``.

**The estimate.** Every sized step also takes one RATTLE step of ``dt`` from the same start
(the companion, 1 kernel step more). Its difference from the result, in the hook position
(m) and the orientation (rad), measures the single step's local error; the result's is that
times the ratio of the two methods' errors: ``1 / (n^q - 1)`` for ``n`` substeps of order
``q`` (2; 1 on the elastic rope), and for the composition the ratio of the two frequency
errors of a harmonic oscillator at the fastest mode's ``omega dt`` (:func:`phase_error`;
lossless sheaves), or ``1 / n^2`` (friction: measured). Times :data:`SAFETY`, the per-step
estimates are summed over the run (the phase errors of the block's oscillations add up, step
after step): :attr:`Integrator.position_bound` and :attr:`Integrator.orientation_bound` are
what the states report. ``n`` is chosen for the next step from this one's estimate so that
the sum stays within ``accuracy`` over ``horizon`` seconds, and never below what the fastest
mode (:func:`~crane_dynamics.model.modes.simulator_modes`, at the current height) needs.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from crane_dynamics.errors import ConfigError, DrumLimitFault
from crane_dynamics.model.dynamics import (
    CMD_BRAKE,
    CMD_HEIGHT,
    CMD_HOIST_SPEED,
    CMD_TRACK,
    drive_step,
    follow,
)
from crane_dynamics.model.jit_cache import direct_entry
from crane_dynamics.model.layout import (
    BRAKE,
    BRAKE_DECELERATION,
    BRIDGE_SPEED,
    COM,
    COMPLIANCE,
    DRUM_SPEED_NOW,
    EFFICIENCY,
    MAX_BRIDGE_ACCELERATION,
    MAX_BRIDGE_SPEED,
    MAX_DRUM_ACCELERATION,
    MAX_DRUM_SPEED,
    MAX_TROLLEY_ACCELERATION,
    MAX_TROLLEY_SPEED,
    ORIENTATION,
    TROLLEY_SPEED,
    VELOCITY,
    XI_NOW,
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
RATE_TIME = 5.0  # s: the sizing follows the estimate's rate averaged over about this long
SPIKE = 10.0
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


def _centroid_z_rate(record: np.ndarray, centre_of_mass: np.ndarray) -> float:
    """The block centroid's vertical speed (m/s) in a record: the centre of mass's less
    omega x (R c)."""
    rx, ry, _ = _rotated(record, centre_of_mass)
    wx, wy = float(record[XI_NOW + 3]), float(record[XI_NOW + 4])
    return float(record[VELOCITY + 2]) - (wx * ry - wy * rx)


def _rotated(record: np.ndarray, c: np.ndarray) -> tuple[float, float, float]:
    """R c for the record's orientation (the centre of mass's offset in the world)."""
    x, y, z, w = (float(v) for v in record[ORIENTATION : ORIENTATION + 4])
    c0, c1, c2 = float(c[0]), float(c[1]), float(c[2])
    return (
        (1.0 - 2.0 * (y * y + z * z)) * c0
        + 2.0 * (x * y - z * w) * c1
        + 2.0 * (x * z + y * w) * c2,
        2.0 * (x * y + z * w) * c0
        + (1.0 - 2.0 * (x * x + z * z)) * c1
        + 2.0 * (y * z - x * w) * c2,
        2.0 * (x * z - y * w) * c0
        + 2.0 * (y * z + x * w) * c1
        + (1.0 - 2.0 * (x * x + y * y)) * c2,
    )


def _differences(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[float, float]:
    """The hook centroid's distance (m) and the orientations' angle (rad) between records."""
    ra, rb = _rotated(a, c), _rotated(b, c)
    squared = 0.0
    for i in range(3):
        delta = float(a[COM + i] - b[COM + i]) - (ra[i] - rb[i])
        squared += delta * delta
    qa, qb = a[ORIENTATION : ORIENTATION + 4], b[ORIENTATION : ORIENTATION + 4]
    # The vector part of qb^-1 qa: sin of half the angle between them (accurate near 0).
    ax, ay, az, aw = (float(v) for v in qa)
    bx, by, bz, bw = (float(v) for v in qb)
    vx = bw * ax - bx * aw - by * az + bz * ay
    vy = bw * ay - by * aw - bz * ax + bx * az
    vz = bw * az - bz * aw - bx * ay + by * ax
    sine = math.sqrt(vx * vx + vy * vy + vz * vz)
    return math.sqrt(squared), 2.0 * math.asin(min(1.0, sine))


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
        self.scratch = [np.empty(sim._record_size) for _ in range(2)]
        self.kernel: Any = drive_step
        self._fastest: dict[int, float] = {}

    def reset(self) -> None:
        """A new run: the bounds start at zero, the step count from the modes."""
        self.position_bound = 0.0
        self.orientation_bound = 0.0
        self.steps = 0
        self.count: int | None = None  # n: substeps or compositions per outer step
        self.rate = 0.0  # the estimate's recent rate (m per s of simulated time)
        self.elapsed = 0.0  # s of simulated time since the reset

    # ---------------------------------------------------------------- sizing

    def fastest_frequency(self) -> float:
        """The fastest mode's frequency (rad/s) at about the current hook height."""
        sim = self.sim
        height = sim._centroid_height()
        key = int(round(height / MODES_SPACING))
        cached = self._fastest.get(key)
        if cached is None:
            try:
                frequencies = sim.modes(key * MODES_SPACING).frequencies
                finite = frequencies[np.isfinite(frequencies)]
                cached = float(finite.max()) if finite.size else 0.0
            except Exception:  # noqa: BLE001  (a height without an equilibrium: here's)
                frequencies = sim.modes().frequencies
                finite = frequencies[np.isfinite(frequencies)]
                cached = float(finite.max()) if finite.size else 0.0
            self._fastest[key] = cached
        return cached

    def _least(self, dt: float, omega: float, method: str) -> int:
        reach = SUZUKI_REACH if method == SUZUKI else SUBSTEP_REACH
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
            return 1.0 / (count**self.order - 1.0)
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
        body = sim._model_views.body
        command = sim._command
        method = self.method
        if method == SUZUKI and (trolley_speed != 0.0 or old[TROLLEY_SPEED] != 0.0):
            method = SUBSTEPS  # a backward stage cannot move the trolley (module docstring)
        omega = self.fastest_frequency()
        least = self._least(dt, omega, method)
        count = least if self.count is None else max(least, self.count)
        if self.fixed is not None:
            count = self.fixed
        if method == SUZUKI:
            stages = tuple(c / count for _ in range(count) for c in SUZUKI_STAGES)
        else:
            stages = (1.0 / count,) * count
        model = sim._model
        limits = (
            float(model[MAX_DRUM_ACCELERATION]),
            float(model[MAX_TROLLEY_ACCELERATION]),
            float(model[MAX_BRIDGE_ACCELERATION]),
        )
        prescribed = method == SUZUKI
        braking = sim.brake_engaged
        s0 = float(old[DRUM_SPEED_NOW])
        dec = float(body[BRAKE_DECELERATION])
        target = follow(
            drum_speed, s0, float(body[MAX_DRUM_SPEED]), float(body[MAX_DRUM_ACCELERATION]) * dt
        )
        b0 = float(old[BRIDGE_SPEED])
        bridge_target = follow(
            bridge_speed,
            b0,
            float(body[MAX_BRIDGE_SPEED]),
            float(body[MAX_BRIDGE_ACCELERATION]) * dt,
        )
        t0 = float(old[TROLLEY_SPEED])
        trolley_target = follow(
            trolley_speed,
            t0,
            float(body[MAX_TROLLEY_SPEED]),
            float(body[MAX_TROLLEY_ACCELERATION]) * dt,
        )
        if hoist_mode:
            z0 = sim._centroid_height()
            v0 = _centroid_z_rate(old, sim.body.centre_of_mass)
            z1 = float(command[CMD_HEIGHT])
            v1 = float(command[CMD_HOIST_SPEED])
        brake_command = float(command[CMD_BRAKE])
        tracking = float(command[CMD_TRACK])
        kernel = self.kernel
        n, d = sim._n, sim._d
        work = sim._work
        current = old
        tau = 0.0
        last = len(stages) - 1
        record = old
        try:
            command[CMD_TRACK] = 0.0
            if prescribed:
                command[CMD_BRAKE] = -1.0
            for k, c in enumerate(stages):
                tau += c
                if prescribed:
                    # Limits that let the prescribed request through, forward or backward
                    # (follow's largest change is the limit times the stage's signed h); the
                    # trolley keeps its own forward (it stands still in a composition).
                    through = math.inf if c > 0.0 else -math.inf
                    model[MAX_DRUM_ACCELERATION] = through
                    model[MAX_BRIDGE_ACCELERATION] = through
                    model[MAX_TROLLEY_ACCELERATION] = limits[1] if c > 0.0 else -math.inf
                if braking:
                    request = s0 - math.copysign(min(abs(s0), dec * tau * dt), s0)
                else:
                    request = s0 + tau * (target - s0)
                if hoist_mode:
                    # The cubic Hermite through (z0, v0) and (z1, v1) at tau.
                    h00 = (1.0 + 2.0 * tau) * (1.0 - tau) ** 2
                    h10 = tau * (1.0 - tau) ** 2
                    h01 = tau * tau * (3.0 - 2.0 * tau)
                    h11 = tau * tau * (tau - 1.0)
                    command[CMD_HEIGHT] = h00 * z0 + h10 * dt * v0 + h01 * z1 + h11 * dt * v1
                    command[CMD_HOIST_SPEED] = (
                        (6.0 * tau * tau - 6.0 * tau) * (z0 - z1) / dt
                        + (3.0 * tau * tau - 4.0 * tau + 1.0) * v0
                        + (3.0 * tau * tau - 2.0 * tau) * v1
                    )
                if k == last:
                    command[CMD_TRACK] = tracking
                    record = np.empty(sim._record_size)
                else:
                    record = self.scratch[k % 2]
                status, where, value = kernel(
                    model,
                    n,
                    d,
                    current,
                    record,
                    command,
                    work,
                    hoist_mode,
                    request if (prescribed or not braking) else drum_speed,
                    c * dt,
                    t0 + tau * (trolley_target - t0),
                    b0 + tau * (bridge_target - b0),
                )
                if kernel is drive_step:
                    kernel = self.kernel = direct_entry(
                        drive_step,
                        model,
                        n,
                        d,
                        current,
                        record,
                        command,
                        work,
                        hoist_mode,
                        request,
                        c * dt,
                        trolley_speed,
                        bridge_speed,
                    )
                if status:
                    sim._raise_fault(status, where, value, float(old[T] + dt), sim.state)
                if k == 0 and not prescribed and brake_command != 0.0:
                    command[CMD_BRAKE] = 0.0  # engaged or released: the state holds it now
                current = record
            record[T] = old[T] + dt
            record[BRAKE] = 1.0 if braking else 0.0
            # The companion: the single RATTLE step of dt from the same start.
            model[MAX_DRUM_ACCELERATION] = limits[0]
            model[MAX_TROLLEY_ACCELERATION] = limits[1]
            model[MAX_BRIDGE_ACCELERATION] = limits[2]
            companion = self.scratch[0]
            command[CMD_TRACK] = 0.0
            command[CMD_BRAKE] = brake_command
            if hoist_mode:
                command[CMD_HEIGHT] = z1
                command[CMD_HOIST_SPEED] = v1
            status, where, value = kernel(
                model,
                n,
                d,
                old,
                companion,
                command,
                work,
                hoist_mode,
                drum_speed,
                dt,
                trolley_speed,
                bridge_speed,
            )
        finally:
            model[MAX_DRUM_ACCELERATION] = limits[0]
            model[MAX_TROLLEY_ACCELERATION] = limits[1]
            model[MAX_BRIDGE_ACCELERATION] = limits[2]
            command[CMD_TRACK] = tracking
            command[CMD_BRAKE] = brake_command
            if hoist_mode:
                command[CMD_HEIGHT] = z1
                command[CMD_HOIST_SPEED] = v1
        if hoist_mode:
            speed = record[DRUM_SPEED_NOW]
            if abs(speed) > sim.max_drum_speed * (1.0 + 1e-9):
                raise DrumLimitFault(
                    f"hoist-height drive needs the drum at {speed:.3f} rad/s at t = "
                    f"{old[T] + dt:.4f} s, beyond its limit {sim.max_drum_speed:.3f} rad/s",
                    sim.state,
                )
        ratio = SAFETY * self._ratio(method, count, omega, dt)
        if status:
            # The single step failed where the sized one did not: no estimate of it.
            position, angle = math.inf, math.inf
        else:
            position, angle = _differences(record, companion, sim.body.centre_of_mass)
            position *= ratio
            angle *= ratio
        self.position_bound += position
        self.orientation_bound += angle
        self.steps = len(stages)
        self._size_next(method, count, least, position / dt, dt)
        return record

    def _size_next(self, method: str, count: int, least: int, rate: float, dt: float) -> None:
        """The count for the next step, from this step's estimate (``rate``: m per s of
        simulated time): the bound so far plus the recent rate over what is left of the
        horizon (at least RATE_TIME seconds) is to stay within the accuracy (past the
        horizon, within the accuracy per horizon)."""
        order = 2 if method == SUZUKI else self.order  # as the estimate falls (_ratio_of)
        if not math.isfinite(rate):
            self.count = min(MAX_STEPS, 2 * count)
            return
        # Smoothed over RATE_TIME seconds (the estimate of the last RATE_TIME seconds over
        # their length): it swings with the block's oscillations. One step's jump (the
        # friction's turn as the drum starts or stops, a release) is no rate: each step counts
        # for at most SPIKE times the accuracy's rate, which a lasting rate still exceeds.
        capped = min(rate, SPIKE * self.accuracy / self.horizon)
        self.rate += (capped - self.rate) * min(1.0, dt / RATE_TIME)
        self.elapsed += dt
        ahead = max(self.horizon - self.elapsed, RATE_TIME)
        budget = self.accuracy * max(1.0, self.elapsed / self.horizon)
        projected = self.position_bound + self.rate * ahead
        if projected > budget:
            grow = min(
                2.0,
                (self.rate * ahead / max(budget - self.position_bound, 1e-3 * budget))
                ** (1.0 / order),
            )
            self.count = min(MAX_STEPS, max(count + 1, math.ceil(count * grow)))
        elif (
            count > least
            and self.position_bound + self.rate * ahead * (count / (count - 1.0)) ** order
            < 0.5 * budget
        ):
            self.count = count - 1
        else:
            self.count = count
