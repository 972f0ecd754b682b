"""Shared test fixtures: the repository paths, the example crane, and a private rclpy context.

ament_index_python needs AMENT_PREFIX_PATH; in the project venv the message packages are
installed under the venv prefix, so default it to that (a ROS install's setup script sets it).
ROS_DOMAIN_ID defaults to one of 100-199 per test run.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
# A DDS domain of this test run's own (inherited by the nodes it starts as processes), so that
# other ROS processes on the machine (another test run, a developer's node) cannot cross-talk.
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))

REPO = Path(__file__).resolve().parents[1]
# Every wait in the tests is bounded by a deadline that only stops a hang; none measures speed.
# Deadlines are written for an idle machine and stretched by this factor, so that the suite
# passes on a loaded one (CI beside other jobs, two CPU hogs): a wait that is met returns at
# once, so this only lengthens a failing run.
DEADLINE_SCALE = float(os.environ.get("CRANE_TEST_DEADLINE_SCALE", "6"))


# Markers by module (pyproject.toml declares them): ``-m "not ros and not slow"`` is the fast
# set a developer runs alone.
ROS_MODULES = {
    "test_node_behaviour",
    "test_node_example",
    "test_node_parameters",
    "test_node_process",
    "test_node_recording",
    "test_node_time",
    "test_recording_node",
    "test_recording_replay",
    "test_recording_crash",
    "test_colcon_install",
}
SLOW_MODULES = {
    "test_model_dynamics",
    "test_colcon_install",
    "test_fuzz",
    "test_packaging",
    "test_recording_crash",
    "test_hardening",
    "test_recording_analysis",
    "test_recording_scenario",
    "test_recording_run",
    "test_recording_cli",
    "test_recording_reference",
    "test_cli_simulate",
    "test_model_config",
}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1] if item.module else ""
        if module in ROS_MODULES:
            item.add_marker(pytest.mark.ros)
        if module in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)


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


def spin_until(
    executor, done: Callable[[], bool], timeout: float, every: Callable[[], None] | None = None
) -> bool:
    """Spin ``executor`` until ``done()`` or ``timeout`` seconds; True if done.

    ``every`` runs between spins (e.g. to publish a command stream). Never sleeps blindly: each
    spin waits at most 10 ms for work, and the deadline bounds the whole wait.
    """
    deadline = time.monotonic() + timeout * DEADLINE_SCALE
    while time.monotonic() < deadline:
        if done():
            return True
        if every is not None:
            every()
        executor.spin_once(timeout_sec=0.01)
    return done()


def install_tick_clock(monkeypatch: pytest.MonkeyPatch) -> dict[str, int]:
    """Runs in-process nodes on a tick clock: each timer tick of a CraneNode advances the
    node's monotonic clock by exactly one tick period before the tick runs. Simulated time
    then moves one publish period per tick whatever the machine's load (a loaded machine
    only slows the run), so behaviour tests cannot fail by speed. Catch-up, drift and the
    real-time factor are tested on a controlled clock in test_node_time.py."""
    from crane_dynamics.node import crane_node

    now = {"ns": 10**15}
    monkeypatch.setattr(crane_node.time, "monotonic_ns", lambda: now["ns"])
    original = crane_node.CraneNode._on_tick

    def tick(node: crane_node.CraneNode) -> None:
        period_ns = int(round(1e9 / (node.settings.publish_rate * node._rtf)))
        now["ns"] += period_ns
        original(node)

    monkeypatch.setattr(crane_node.CraneNode, "_on_tick", tick)
    return now


@pytest.fixture
def tick_clock(monkeypatch: pytest.MonkeyPatch) -> dict[str, int]:
    """:func:`install_tick_clock` for one test."""
    return install_tick_clock(monkeypatch)


@pytest.fixture
def spin():
    """:func:`spin_until` as a fixture."""
    return spin_until


def recorded_tf_tree(path: Path) -> dict[str, list[str]]:
    """Every child frame of a recording's ``/tf`` and ``/tf_static`` with its chain of parents
    up to the root, read as Foxglove reads them (the mcap reader, mcap_ros2's decoder)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    parents: dict[str, str] = {}
    with open(path, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for _, _, _, msg in reader.iter_decoded_messages(topics=["/tf", "/tf_static"]):
            for transform in msg.transforms:
                parents[transform.child_frame_id] = transform.header.frame_id
    chains: dict[str, list[str]] = {}
    for child in parents:
        chain, frame = [], child
        while frame in parents and len(chain) < 20:
            frame = parents[frame]
            chain.append(frame)
        chains[child] = chain
    return chains


@pytest.fixture
def tf_tree():
    """:func:`recorded_tf_tree` as a fixture."""
    return recorded_tf_tree
