"""An LQR designed on crane_dynamics.linearize() regulates the nonlinear model: a 1 m trolley
jog, open loop and under the LQR, on the simulator itself."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from conftest import REPO

import crane_dynamics as cd

pytestmark = pytest.mark.slow

DT = 0.05
HEIGHT = -20.0
DESIGN_STATES = ("x", "ry", "vx", "wy", "trolley_position", "trolley_speed_state")


def test_lqr_from_the_linear_model_damps_the_swing_of_a_jog():
    crane = cd.load_crane(REPO / "config" / "polar_crane.yaml")  # eta 0.98: friction too
    sim = cd.Simulator(crane, track_equilibrium=False)
    start = sim.equilibrium(hook_height=HEIGHT, drum_speed=0.0)
    sim.reset(hook_position=start.hook_position, at_equilibrium=True)
    lin = cd.linearize(sim, float(sim.state.hook_position[2]), DT)
    d = lin.discrete
    index = [d.state_index(name) for name in DESIGN_STATES]
    speed = DESIGN_STATES.index("trolley_speed_state")
    # The design input is the trolley's acceleration w (the speed command v + dt w), so that
    # the drive's acceleration limit is a bound on the input.
    a = d.A[np.ix_(index, index)] + np.outer(d.B[index, 1], np.eye(len(index))[speed])
    b = DT * d.B[index, 1:2]
    period = cd.modes(crane, HEIGHT).period("x swing")
    swing = 1 / 0.01**2
    q = np.diag([swing, 0.0, swing * (period / (2 * math.pi)) ** 2, 0.0, 1 / 0.1**2, 1 / 0.1**2])
    gain, _, poles = control.dlqr(a, b, q, np.array([[1 / 0.03**2]]))
    assert np.abs(poles).max() < 1.0
    limit = crane.travel.trolley_max_acceleration
    target = 1.0

    def jog(closed: bool) -> tuple[float, float]:
        sim.reset(hook_position=start.hook_position, at_equilibrium=True)
        x0 = sim.state.hook_position_trolley[0]
        offsets = []
        for k in range(int(6 * period / DT)):
            state = sim.state
            if closed:
                deviation = np.concatenate((lin.deviation(state), lin.speed_deviation(state)))
                z = deviation[index]
                z[DESIGN_STATES.index("trolley_position")] -= target
                w = float(np.clip(-(gain @ z)[0], -limit, limit))
                command = state.trolley_speed + DT * w
            else:
                command = 0.1 if k * DT < target / 0.1 else 0.0  # 10 s at 0.1 m/s
            sim.step(0.0, DT, trolley_speed=float(command))
            offsets.append(sim.state.hook_position_trolley[0] - x0)
        last = np.array(offsets[-int(period / DT) :])
        return 0.5 * float(last.max() - last.min()), sim.state.trolley_position

    open_loop, moved_open = jog(False)
    regulated, moved = jog(True)
    print(
        f"1 m jog at z {HEIGHT}: residual swing open loop {open_loop * 1e3:.2f} mm, "
        f"LQR {regulated * 1e3:.3f} mm ({100 * regulated / open_loop:.2f} %), "
        f"trolley at {moved:.4f} m"
    )
    assert moved_open == pytest.approx(target, abs=1e-9)
    assert open_loop > 0.02
    assert regulated < 0.05 * open_loop
    assert moved == pytest.approx(target, abs=0.05)
