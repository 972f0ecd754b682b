"""Benchmark of the compiled model on the paper's lift: real-time factor and step time.

Runs the paper's 25 m lift (config/scenarios/paper_lift.yaml) on one core with
  - the dynamic model driven by drum speed (the node's case) at dt = 0.02 s (50 Hz), with
    default settings (the static pose tracked every step) and without tracking,
  - the same at dt = 0.05 s, and driven by the prescribed hoist height (the paper's case),
  - the static model: the equilibrium path, one equilibrium per output step,
and prints the real-time factor (simulated seconds per wall second), the mean and p99 step
time, the tracking's share of the step (three ways: medians of separate runs, interleaved
runs, and each step's fastest of several runs), and the cold and warm start (first import compiles the
kernels or loads them from numba's cache). Only the step is timed: reading a state's fields is
the caller's cost (states are built lazily), and so is keeping every state (about 11 kB each,
fresh memory the first time it is touched). Python's cyclic garbage collector is frozen after
the warm-up, as a long-running node or study should do (``gc.freeze()``): its full collections
walk every object numba and scipy loaded, tens of microseconds a step. Usage: python bench/bench_model.py [--seconds S] [--repeats N] [--no-start]
"""

from __future__ import annotations

import argparse
import gc
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TURN = 250  # steps a simulator takes in one turn of the interleaved comparison


def start_time() -> float:
    """Seconds for a fresh interpreter to import the package and build a Simulator."""
    code = (
        "import time; t = time.perf_counter(); import crane_dynamics as cd; "
        "cd.Simulator(cd.load_crane('config/polar_crane.yaml')).step(0.5, 0.02); "
        "print(time.perf_counter() - t)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
        env=dict(os.environ),
    )
    return float(out.stdout.strip())


def run(label: str, make_step, inputs: list[tuple], dt: float, repeats: int) -> float:
    """Times ``step(*args)`` for each of ``inputs`` (computed beforehand: the drive profile's
    own Python is not the model's cost), ``repeats`` times, each on a fresh simulator from
    ``make_step()``; prints the run with the median mean step (a shared machine's speed
    drifts by tens of percent from minute to minute) and the spread of the others."""
    runs = []
    worst = [0.0]
    for _ in range(repeats):
        runs.append(_timed(make_step(), inputs, worst))
    runs.sort(key=lambda t: float(t.mean()))
    times = runs[len(runs) // 2]
    means = ", ".join(f"{t.mean() * 1e6:.0f}" for t in runs)
    print(
        f"{label:<46} RTF {len(inputs) * dt / times.sum():8.1f}x  mean step "
        f"{times.mean() * 1e6:7.1f} us  p99 {np.percentile(times, 99) * 1e6:7.1f} us  "
        f"dt {dt:g} s  rope-length error {worst[0]:.1e} m  (runs' means {means} us)"
    )
    return float(times.mean())


def _timed(step, inputs: list[tuple], worst: list[float] | None = None) -> np.ndarray:
    """Each call's wall time; the largest |rope-length error| into ``worst[0]``."""
    times = np.empty(len(inputs))
    for k, args in enumerate(inputs):
        begin = time.perf_counter()
        state = step(*args)
        times[k] = time.perf_counter() - begin
        # Read outside the timer (a caller pays only for the fields it reads), and the state
        # not kept: keeping every state is the caller's choice (fresh memory).
        if worst is not None:
            worst[0] = max(worst[0], abs(state.rope_length_error))
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seconds",
        type=float,
        default=None,
        help="simulated seconds per case (default: the whole lift)",
    )
    parser.add_argument("--no-start", action="store_true", help="skip the start-time runs")
    parser.add_argument(
        "--repeats", type=int, default=3, help="runs per case; the median is printed (default 3)"
    )
    parser.add_argument(
        "--gc", action="store_true", help="leave Python's garbage collector running (not frozen)"
    )
    args = parser.parse_args()
    if not args.no_start:
        cold_dir = ROOT / "out" / "bench-numba-cold"
        env_backup = os.environ.get("NUMBA_CACHE_DIR")
        os.environ["NUMBA_CACHE_DIR"] = str(cold_dir / str(time.time_ns()))
        cold = start_time()
        warm = start_time()
        if env_backup is None:
            del os.environ["NUMBA_CACHE_DIR"]
        else:
            os.environ["NUMBA_CACHE_DIR"] = env_backup
        print(
            f"start: cold (compiling the kernels) {cold:.1f} s, warm (numba's cache) {warm:.2f} s"
        )

    import crane_dynamics as cd
    from crane_dynamics.scenario import load_scenario

    scenario = load_scenario(ROOT / "config" / "scenarios" / "paper_lift.yaml")
    crane = cd.load_crane(scenario.crane_path)
    duration = args.seconds or scenario.profile.duration
    profile = scenario.profile
    print(
        f"paper lift: {crane.name}, {len(crane.span_names)} spans, {len(crane.pulley_ids)} "
        f"pulleys, {duration:.0f} s simulated per case"
    )
    drum_rate = 12 / (2 * crane.drum.pitch_radius)  # rad of drum per metre of lift
    cd.Simulator(crane).step(0.1, 0.02)  # warm: every kernel loaded
    if not args.gc:
        gc.freeze()
    print(f"garbage collector: {'running' if args.gc else 'frozen after the warm-up'}")
    repeats = max(1, args.repeats)

    def fresh(track: bool) -> cd.Simulator:
        sim = cd.Simulator(crane, track_equilibrium=track)
        sim.reset(hook_position=scenario.hook_position)
        return sim

    def drum_inputs(dt: float) -> list[tuple]:
        """The lift's drum-speed steps at ``dt``: (drum speed, dt) at each step's end."""
        return [(drum_rate * profile.speed((k + 1) * dt), dt) for k in range(int(duration / dt))]

    z0 = fresh(False).state.hook_position[2]
    means = {}
    for track in (True, False):
        for dt in (0.02, 0.05):
            label = f"dynamic, drum speed, {'tracking' if track else 'no tracking'}"
            inputs = drum_inputs(dt)
            means[track, dt] = run(
                label, lambda track=track: fresh(track).step, inputs, dt, repeats
            )
    for dt in (0.02, 0.05):
        inputs = [
            (z0 + profile.distance((k + 1) * dt), dt, profile.speed((k + 1) * dt))
            for k in range(int(duration / dt))
        ]
        run(
            "dynamic, prescribed hoist height, no tracking",
            lambda: fresh(False).step_hoist,
            inputs,
            dt,
            repeats,
        )
    period = scenario.output_period
    inputs = [
        (None, z0 + profile.distance((k + 1) * period)) for k in range(int(duration / period))
    ]
    run(
        "static, equilibrium path at each output step",
        lambda: fresh(False).equilibrium,
        inputs,
        period,
        1,
    )
    for dt in (0.02, 0.05):
        share = (means[True, dt] - means[False, dt]) / means[True, dt]
        print(
            f"tracking's share of the step at dt {dt:g} s: {100 * share:.0f} % (medians of "
            f"separate runs)"
        )
    # The share again with the two interleaved: a tracked and an untracked simulator step the
    # same lift in turns of TURN steps, the first of each turn alternating, so that both see
    # the machine at the same speed and neither always runs first. (Whole lifts run back to
    # back, tracked first, read 20 % at dt 0.05 s, and 9 % the other way round: at that dt a
    # lift is 0.1 s, and the second run of a pair ran faster.)
    for dt in (0.02, 0.05):
        inputs = drum_inputs(dt)
        shares = []
        for _ in range(repeats):
            steps = {True: fresh(True).step, False: fresh(False).step}
            spent = {True: 0.0, False: 0.0}
            for turn, start in enumerate(range(0, len(inputs), TURN)):
                order = (True, False) if turn % 2 == 0 else (False, True)
                for track in order:
                    spent[track] += float(_timed(steps[track], inputs[start : start + TURN]).sum())
            shares.append((spent[True] - spent[False]) / spent[True])
        listed = ", ".join(f"{100 * x:.0f}" for x in sorted(shares))
        print(
            f"tracking's share, interleaved, dt {dt:g} s: {100 * float(np.median(shares)):.0f} %"
            f" (runs: {listed} %)"
        )
    # The share once more from each step's fastest of 2 * repeats runs, tracked and untracked
    # alternating: a step's minimum is its cost with the machine at its fast speed, so the
    # machine's slow minutes (the step at half speed) drop out of both sums.
    for dt in (0.02, 0.05):
        inputs = drum_inputs(dt)
        fastest = {True: np.full(len(inputs), np.inf), False: np.full(len(inputs), np.inf)}
        for run_index in range(2 * repeats):
            order = (True, False) if run_index % 2 == 0 else (False, True)
            for track in order:
                np.minimum(fastest[track], _timed(fresh(track).step, inputs), out=fastest[track])
        tracked, untracked = float(fastest[True].sum()), float(fastest[False].sum())
        print(
            f"tracking's share, each step's fastest of {2 * repeats} runs, dt {dt:g} s: "
            f"{100 * (tracked - untracked) / tracked:.0f} % (mean step {tracked / len(inputs) * 1e6:.1f}"
            f" us tracked, {untracked / len(inputs) * 1e6:.1f} us untracked)"
        )


if __name__ == "__main__":
    main()
