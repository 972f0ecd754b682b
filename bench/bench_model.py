"""Benchmark of the core model on the paper's lift: real-time factor and step time.

Runs the paper's 25 m lift (config/scenarios/paper_lift.yaml) on one core with
  - the dynamic model driven by the prescribed hoist height (the paper's case),
  - the dynamic model driven by drum speed (the node's case), at two step sizes,
  - the static model: the equilibrium path, one equilibrium per output step,
and prints the real-time factor (simulated seconds per wall second), the mean and p99 step time,
and the rope-length error. Usage: python bench/bench_model.py [--seconds S]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import crane_dynamics as cd
from crane_dynamics.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def run(label: str, step, count: int, dt: float) -> None:
    times = np.empty(count)
    worst = 0.0
    for k in range(count):
        start = time.perf_counter()
        state = step(k)
        times[k] = time.perf_counter() - start
        worst = max(worst, abs(state.rope_length_error))
    wall = times.sum()
    print(f"{label:<44} RTF {count * dt / wall:7.1f}x  mean step {times.mean() * 1e6:7.0f} us  "
          f"p99 {np.percentile(times, 99) * 1e6:7.0f} us  dt {dt:g} s  "
          f"rope-length error {worst:.1e} m")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=None,
                        help="simulated seconds per case (default: the whole lift)")
    args = parser.parse_args()
    scenario = load_scenario(ROOT / "config" / "scenarios" / "paper_lift.yaml")
    crane = cd.load_crane(scenario.crane_path)
    duration = args.seconds or scenario.profile.duration
    print(f"paper lift: {crane.name}, {len(crane.span_names)} spans, {len(crane.pulley_ids)} "
          f"pulleys, {duration:.0f} s simulated per case")

    for dt in (scenario.step, 0.02):
        sim = cd.Simulator(crane, track_equilibrium=False)
        z0 = sim.reset(hook_position=scenario.hook_position).hook_position[2]
        profile = scenario.profile
        run("dynamic, prescribed hoist height", lambda k, s=sim, d=dt: s.step_hoist(
            z0 + profile.distance((k + 1) * d), d, hoist_speed=profile.speed((k + 1) * d)),
            int(duration / dt), dt)
    drum_rate = 12 / (2 * crane.drum.pitch_radius)   # rad of drum per metre of lift
    for dt in (scenario.step, 0.02):
        sim = cd.Simulator(crane, track_equilibrium=False)
        sim.reset(hook_position=scenario.hook_position)
        run("dynamic, drum speed", lambda k, s=sim, d=dt: s.step(
            drum_rate * profile.speed((k + 1) * d), d), int(duration / dt), dt)
    sim = cd.Simulator(crane, track_equilibrium=False)
    z0 = sim.reset(hook_position=scenario.hook_position).hook_position[2]
    period = scenario.output_period
    run("static, equilibrium path at each output step", lambda k, s=sim: s.equilibrium(
        hook_height=z0 + profile.distance((k + 1) * period)), int(duration / period), period)


if __name__ == "__main__":
    main()
