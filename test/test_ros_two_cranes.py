"""Two cranes in one ROS graph, each in its namespace (as two launches under
PushRosNamespace start them): their TF trees, as each records the TF messages it publishes,
are fully prefixed with the namespace and disjoint, and each resolves to its own world."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_two_namespaced_cranes_have_disjoint_prefixed_tf_trees(world, tmp_path, tf_tree):
    paths = {name: tmp_path / f"{name}.mcap" for name in ("craneA", "craneB")}
    nodes = {
        name: world.crane(namespace=f"/{name}", record_path=str(path), start_at_equilibrium=True)
        for name, path in paths.items()
    }
    probes = {name: world.probe(namespace=f"/{name}") for name in nodes}
    for node in nodes.values():
        world.connect(node)
    assert world.spin(
        lambda: all(len(p.poses) >= 20 for p in probes.values()),
        5.0,
        every=lambda: [p.send(0.5) for p in probes.values()],
    )
    for node in nodes.values():
        node.destroy_node()  # finalises each file
    trees = {name: tf_tree(path) for name, path in paths.items()}
    for name, chains in trees.items():
        frames = set(chains) | {frame for chain in chains.values() for frame in chain}
        assert frames and all(frame.startswith(f"{name}/") for frame in frames), frames
        assert all(chain[-1] == f"{name}/world" for chain in chains.values()), chains
        assert sum(frame.endswith("_axle") for frame in chains) >= 12  # the drum and pulleys
    assert not (set(trees["craneA"]) & set(trees["craneB"]))
