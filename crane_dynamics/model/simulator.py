"""UNDER CONSTRUCTION: the Simulator's public signature; the physics lands next."""

from __future__ import annotations


class Simulator:
    """Steps a crane. Signature only, for now; every method raises NotImplementedError."""

    def __init__(self, crane, track_equilibrium: bool = True):
        self.crane = crane
        self.track_equilibrium = track_equilibrium

    def reset(self, hook_position=None, at_equilibrium=False):
        raise NotImplementedError("model core under construction")

    def step(self, drum_speed, dt):
        raise NotImplementedError("model core under construction")

    def step_hoist(self, height, dt, hoist_speed=None):
        raise NotImplementedError("model core under construction")

    def equilibrium(self, drum_angle=None, hook_height=None):
        raise NotImplementedError("model core under construction")
