"""Input shapers on the model's swing period: a 5 m trolley move in the simulator, shaped and
not, and the shapers' residuals against Singer and Seering's closed-form vibration ratio."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import REPO

import crane_dynamics as cd
from crane_dynamics.control import Shaper, SwingPeriods, shaper
from crane_dynamics.control.moves import TrapezoidMove, residual_swing
from crane_dynamics.errors import ConfigError

pytestmark = pytest.mark.slow

DT = 0.05
HEIGHT = -20.0
MOVE = TrapezoidMove(5.0, 0.3, 0.1)  # the crane's trolley limits: 0.3 m/s, 0.1 m/s^2


@pytest.fixture(scope="module")
def cranes() -> dict[float, cd.Crane]:
    crane = cd.load_crane(REPO / "config" / "polar_crane.yaml")
    return {eta: dataclasses.replace(crane, efficiency=eta) for eta in (1.0, 0.98)}


def _move(crane, kind, period_ratio=1.0, hoist=0.0, periods=None):
    """The residual swing (m) after a 5 m move from rest at HEIGHT: unshaped (kind None) or
    shaped on the model's period times ``period_ratio`` (or on ``periods`` at the hook's
    height), with the drum at ``hoist`` rad/s."""
    sim = cd.Simulator(crane, track_equilibrium=False)
    start = sim.equilibrium(hook_height=HEIGHT, drum_speed=0.0)
    sim.reset(hook_position=start.hook_position, at_equilibrium=True)
    period = cd.modes(crane, HEIGHT).period("x swing")
    shaped = None if kind is None else Shaper(kind)
    x0 = sim.state.hook_position_trolley[0]
    tail = 0.0 if shaped is None else shaped.impulses.duration(period * period_ratio * 1.1)
    end = MOVE.duration + tail
    times, offsets = [], []
    t = 0.0
    while t < end + 1.2 * period:
        z = sim.state.hook_position[2]
        design = period * period_ratio if periods is None else periods(z)
        command = MOVE.velocity(t)
        if shaped is not None:
            command = shaped(t, command, design)
        drum = hoist if t < MOVE.duration else 0.0
        state = sim.step(drum, DT, trolley_speed=float(command))
        t = state.t
        times.append(t)
        offsets.append(state.hook_position_trolley[0] - x0)
    final_period = cd.modes(crane, float(sim.state.hook_position[2])).period("x swing")
    residual = residual_swing(np.array(times), np.array(offsets), final_period, end + DT)
    return residual, sim.state.trolley_position


@pytest.fixture(scope="module")
def unshaped(cranes):
    return {eta: _move(crane, None) for eta, crane in cranes.items()}


def test_the_unshaped_move_swings(unshaped):
    for residual, position in unshaped.values():
        assert residual > 0.1
        assert position == pytest.approx(5.0, abs=1e-9)


@pytest.mark.parametrize("eta", [1.0, 0.98])
def test_shaped_moves_leave_a_fraction_of_the_unshaped_swing(cranes, unshaped, eta):
    base, _ = unshaped[eta]
    ratios = {}
    for kind, off in (
        ("zv", 1.0),
        ("zvd", 1.0),
        ("ei", 1.0),
        ("zv", 1.05),
        ("zvd", 1.05),
        ("zvd", 0.95),
        ("ei", 1.05),
    ):
        residual, position = _move(cranes[eta], kind, off)
        ratios[(kind, off)] = residual / base
        assert position == pytest.approx(5.0, abs=1e-6)
        print(
            f"eta {eta}: {kind} at {off:.2f} x the period: residual {residual * 1e3:.3f} mm, "
            f"{100 * residual / base:.3f} % of unshaped ({base * 1e3:.1f} mm)"
        )
    if eta == 1.0:
        assert ratios[("zv", 1.0)] <= 0.05
        assert ratios[("zvd", 1.05)] < 0.10 and ratios[("zvd", 0.95)] < 0.10
    # Against the closed form: the shapers' vibration ratio at the period error. The move's
    # two speed ramps each start a swing, both shaped: the ratio holds for their sum.
    for (kind, off), measured in ratios.items():
        predicted = shaper(kind).residual(1.0 / off)
        assert measured == pytest.approx(predicted, abs=0.006, rel=0.15), (kind, off)


def test_the_shaper_follows_the_period_as_the_hook_hoists(cranes):
    """Hoisting 0.9 rad/s (about 0.1 m/s) during the move: shaped on the period at the hook's
    height (the delays by the swing's phase) it leaves less than on the period at the start."""
    crane = cranes[1.0]
    periods = SwingPeriods(crane, heights=np.linspace(-24.0, -12.0, 7))
    base, _ = _move(crane, None, hoist=0.9)
    fixed, _ = _move(crane, "zvd", hoist=0.9)
    updated, position = _move(crane, "zvd", hoist=0.9, periods=periods)
    print(
        f"hoisting: unshaped {base * 1e3:.1f} mm, ZVD on the start period "
        f"{100 * fixed / base:.2f} %, on the period at the height {100 * updated / base:.2f} %"
    )
    assert updated < fixed
    assert updated / base < 0.05
    # The delays shrink with the period, so the shaped speed covers a little less than its
    # command (examples/anti_sway_controller.py shapes the position too and closes on it).
    print(f"hoisting: the shaped speed moved the trolley {position:.4f} m")
    assert position == pytest.approx(5.0, abs=0.1)


def test_swing_periods_interpolate_modes(cranes):
    crane = cranes[1.0]
    periods = SwingPeriods(crane, heights=np.linspace(-26.0, -6.0, 9))
    for z in (-21.3, -9.1):
        assert periods(z) == pytest.approx(cd.modes(crane, z).period("x swing"), rel=1e-4)


def test_impulses_sum_to_one_and_cancel_at_the_design_period():
    for kind in ("zv", "zvd", "ei"):
        impulses = shaper(kind)
        assert impulses.amplitudes.sum() == pytest.approx(1.0)
        assert (impulses.amplitudes > 0).all()
    assert shaper("zv").residual(1.0) < 1e-12
    assert shaper("zvd").residual(1.0) < 1e-12
    assert shaper("ei").residual(1.0) == pytest.approx(0.05)
    # A damped ZV cancels a damped swing.
    damped = cd.control.zv(0.1)
    assert damped.residual(1.0, 0.1) < 1e-12
    assert math.isclose(damped.amplitudes[0], 1 / (1 + math.exp(-0.1 * math.pi / math.sqrt(0.99))))


def test_bad_shaper_arguments_name_the_argument():
    with pytest.raises(ConfigError, match="shaper"):
        shaper("zvdd")
    with pytest.raises(ConfigError, match="period"):
        Shaper("zv")(0.0, 1.0, -1.0)
    with pytest.raises(ConfigError, match="damping"):
        cd.control.zv(1.5)
