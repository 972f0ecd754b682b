"""Shared test fixtures: the repository paths, the example crane, a private rclpy context, the
tick clock and the in-process world of nodes (node_helpers.World).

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

# The optional dependencies (no rosdep key, or test-only) and what installs them: a test that
# needs one skips with this reason where it is missing, so `colcon test` runs the rest.
OPTIONAL = {
    "zstandard": "pip install zstandard (zstd-compressed recordings)",
    "pandas": "pip install pandas (crane-dynamics study)",
    "pyarrow": "pip install pyarrow (crane-dynamics study)",
    "dask": "pip install dask distributed (crane-dynamics study)",
    "distributed": "pip install dask distributed (crane-dynamics study)",
    "SALib": "pip install SALib (crane-dynamics study's sensitivity indices)",
    "hypothesis": "pip install hypothesis (property-based tests)",
    "urdf_parser_py": "pip install urdfdom-py, or apt install ros-jazzy-urdfdom-py",
}


def missing(module: str) -> str:
    """The skip reason of a test that needs ``module``, for ``pytest.importorskip`` at a test
    module's top."""
    return f"{module} is not installed: {OPTIONAL[module]}"


def needs(module: str) -> pytest.MarkDecorator:
    """A test's mark: skip it, saying what to install, unless ``module`` imports."""
    import importlib.util

    return pytest.mark.skipif(
        importlib.util.find_spec(module) is None,
        reason=missing(module),
    )


# Every wait in the tests is bounded by a deadline that only stops a hang; none measures speed.
# Deadlines are written for an idle machine and stretched by this factor, so that the suite
# passes on a loaded one (CI beside other jobs, two CPU hogs): a wait that is met returns at
# once, so this only lengthens a failing run.
DEADLINE_SCALE = float(os.environ.get("CRANE_TEST_DEADLINE_SCALE", "6"))


@pytest.fixture(autouse=True)
def rclpy_only_when_marked_ros(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch):
    """A test without the ``ros`` marker fails if it starts an rclpy context, so that
    ``-m "not ros"`` runs no node (test_suite_markers.py checks the markers from the source;
    this catches what the source does not show, such as a helper that starts rclpy)."""
    context = sys.modules.get("rclpy.context")
    if context is None or request.node.get_closest_marker("ros") is not None:
        return

    def refuse(*args, **kwargs):
        pytest.fail(f"{request.node.nodeid} starts rclpy without pytest.mark.ros", pytrace=False)

    monkeypatch.setattr(context.Context, "init", refuse)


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


@pytest.fixture
def world(ros_context, tick_clock):
    """Nodes and probes in one executor (node_helpers.World), the nodes on the tick clock;
    destroyed after the test."""
    from node_helpers import World

    world = World(ros_context)
    yield world
    world.close()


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
