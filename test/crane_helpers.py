"""Hand-built cranes and states shared by the model and message tests: a state whose every
value is known (for the message builders), and two parallel vertical falls to a pulley at the
centre of mass (a crane whose swing is the simple pendulum). No simulation, no rclpy."""

from __future__ import annotations

import math

import numpy as np

from crane_dynamics.model.config import crane_from_dict
from crane_dynamics.model.state import CraneState

G = 9.80665  # m/s^2, standard gravity (the crane files' gravity)


def make_state(crane, *, orientation=(0.0, 0.0, 0.0, 1.0), static=True) -> CraneState:
    n_spans, n_pulleys = len(crane.span_names), len(crane.pulley_ids)
    rng = np.random.default_rng(3)
    starts = rng.normal(size=(n_spans, 3))
    return CraneState(
        t=1.25,
        hook_position=np.array([0.1, -0.2, -29.5]),
        hook_orientation=np.array(orientation, dtype=float),
        hook_velocity=np.array([0.01, 0.02, 0.108]),
        hook_angular_velocity=np.array([0.001, -0.002, 0.003]),
        static_position=np.array([0.0, 0.0, -29.4]) if static else np.full(3, np.nan),
        static_orientation=np.array([0.0, 0.0, 0.0, 1.0]) if static else np.full(4, np.nan),
        drum_angle=2.5,
        drum_speed=1.0,
        drum_entry_points=np.zeros((2, 3)),
        drum_entry_angles=np.zeros(2),
        wound_length=np.zeros(2),
        span_tensions=np.linspace(80e3, 91e3, n_spans),
        span_starts=starts,
        span_ends=starts + 1.0,
        span_lengths=np.full(n_spans, math.sqrt(3)),
        pulley_angles=np.arange(n_pulleys, dtype=float),
        pulley_speeds=-np.arange(n_pulleys, dtype=float) / 10.0,
        pulley_tight_angles=np.zeros(n_pulleys),
        pulley_slack_angles=np.zeros(n_pulleys),
        kinetic_energy=0.0,
        potential_energy=0.0,
        drum_work=0.0,
        friction_loss=0.0,
        rope_length_error=0.0,
        hoist_height=0.5,
        # The trolley and the bridge at 0: the trolley frame is the world's.
        trolley_position=0.0,
        trolley_speed=0.0,
        bridge_angle=0.0,
        bridge_speed=0.0,
        travel_work=0.0,
        hook_position_trolley=np.array([0.1, -0.2, -29.5]),
        brake_engaged=False,
    )


def parallel_fall_crane(length: float):
    """Two vertical falls of length ``length`` (between circle centres) from a drum and a dead
    end, through one movable pulley whose centre is the block's centre of mass."""
    return crane_from_dict(
        {
            "name": "parallel_falls",
            "efficiency": 1.0,
            "block": {
                "mass": 1000.0,
                "inertia": [100.0, 100.0, 100.0],
                "start_position": [0.0, 0.0, -length],
            },
            "load": {"mass": 9000.0, "mount_point": [0.0, 0.0, 0.0]},
            "pulleys": [
                {"id": 1, "diameter": 0.5, "centre": [0, 0, 0], "shaft": [0, 1, 0], "body": "block"}
            ],
            "drum": {
                "type": "single",
                "pitch_radius": 0.3,
                "groove_pitch": 0.015,
                "centre": [-0.55, 0.0, 0.0],
                "axis": [0, -1, 0],
                "max_speed": 1.0,
                "max_acceleration": 1.0,
                "ends": [
                    {
                        "id": "drum",
                        "entry": [-0.25, 0.1, 0.0],
                        "travel": "toward_centre",
                        "groove_limits": [-0.5, -0.05],
                    }
                ],
            },
            "anchors": [{"id": "dead_end", "point": [0.25, 0.0, 0.0], "body": "trolley"}],
            "reeving": {"from": "drum", "via": [{"pulley": 1, "wrap": "cw"}], "to": "dead_end"},
        }
    )
