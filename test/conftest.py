"""Shared test fixtures: the repository paths, the example crane, and a private rclpy context.

ament_index_python needs AMENT_PREFIX_PATH; in the project venv the message packages are
installed under the venv prefix, so default it to that (a ROS install's setup script sets it).
ROS_DOMAIN_ID defaults to one of 100-199 per test run.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Callable

import pytest

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
# A DDS domain of this test run's own (inherited by the nodes it starts as processes), so that
# other ROS processes on the machine (another test run, a developer's node) cannot cross-talk.
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels() -> None:
    """Compile (or load) the model's numba kernels once, before any test: the node and CLI
    tests start processes that must find them in the cache rather than compile for a minute
    inside a test's deadline."""
    import crane_dynamics as cd

    sim = cd.Simulator(cd.load_crane(REPO / "config" / "polar_crane.yaml"))
    sim.step(0.5, 0.02)
    sim.step_hoist(sim.state.hook_position[2] + 1e-3, 0.02, hoist_speed=0.05)
    sim.equilibrium(hook_height=-25.0)
    sim.modes()


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO


@pytest.fixture(scope="session")
def example_crane():
    """The paper's example crane, from config/polar_crane.yaml."""
    import crane_dynamics as cd

    return cd.load_crane(REPO / "config" / "polar_crane.yaml")


@pytest.fixture
def ros_context():
    """A private, initialised rclpy Context, shut down after the test."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


def spin_until(executor, done: Callable[[], bool], timeout: float,
               every: Callable[[], None] | None = None) -> bool:
    """Spin ``executor`` until ``done()`` or ``timeout`` seconds; True if done.

    ``every`` runs between spins (e.g. to publish a command stream). Never sleeps blindly: each
    spin waits at most 10 ms for work, and the deadline bounds the whole wait.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if done():
            return True
        if every is not None:
            every()
        executor.spin_once(timeout_sec=0.01)
    return done()


@pytest.fixture
def spin():
    """:func:`spin_until` as a fixture."""
    return spin_until
