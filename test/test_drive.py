"""One drive: the scenario runner and re-simulation step the model through drive.step."""

from __future__ import annotations

import pytest

import crane_dynamics as cd
from crane_dynamics.drive import DRUM_SPEED, HOOK_HEIGHT, Drive, DriveInput, Profile, step

pytestmark = []


@pytest.fixture(scope="module")
def crane():
    from conftest import REPO

    return cd.load_crane(REPO / "config" / "polar_crane.yaml")


def test_profile_distance_is_the_integral_of_the_speed() -> None:
    profile = Profile(((0.0, 0.0), (2.0, 1.0), (5.0, 1.0), (7.0, 0.0), (8.0, 0.0)))
    assert profile.duration == 8.0
    assert profile.distance(2.0) == pytest.approx(1.0)  # the ramp's triangle
    assert profile.distance(8.0) == pytest.approx(1.0 + 3.0 + 1.0)
    assert profile.speed(1.0) == pytest.approx(0.5) and profile.speed(9.0) == 0.0


def test_hook_height_input_is_the_start_plus_the_distance() -> None:
    drive = Drive(HOOK_HEIGHT, Profile(((0.0, 0.0), (1.0, 0.2), (3.0, 0.2))))
    value = drive.input_at(2.0, start_height=-30.0)
    assert value == DriveInput(HOOK_HEIGHT, -30.0 + 0.1 + 0.2, 0.2)
    assert Drive(DRUM_SPEED, drive.profile).input_at(2.0, -30.0) == DriveInput(DRUM_SPEED, 0.2)


def test_step_is_the_simulator_call_of_each_kind(crane) -> None:
    a, b = cd.Simulator(crane), cd.Simulator(crane)
    a.reset(at_equilibrium=True)
    b.reset(at_equilibrium=True)
    for _ in range(5):
        sa = step(a, DriveInput(DRUM_SPEED, 0.5), 0.05)
        sb = b.step(0.5, 0.05)
    assert (sa.hook_position == sb.hook_position).all()
    start = a.state.hook_position[2]
    sa = step(a, DriveInput(HOOK_HEIGHT, start + 0.001, 0.02), 0.05)
    sb = b.step_hoist(start + 0.001, 0.05, hoist_speed=0.02)
    assert (sa.span_tensions == sb.span_tensions).all()
