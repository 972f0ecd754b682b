"""The pipeline beside the step: one process, one table of ratios against the bare step.

Every stage is timed here, in this process (the first start and the hour's ``simulate`` in
subprocesses, as a user meets them), and set against the bare step of the same run: the
paper's lift (config/scenarios/paper_lift.yaml, 5,300 steps) stepped by ``run_scenario``
alone. CPU times (``time.process_time``) are printed beside wall times: on a machine shared
with other work they move less.

Rows:
  step only            run_scenario of the paper lift (the unit of the table)
  step + record        the same with the recording of ``simulate --out`` (target: + <= 1 s)
  hour simulate --out  the whole process, one hour of lifting (target: >= 500x real time)
  node tick            the share of the node's 50 Hz tick spent in the recorder (< 5 %)
  load (hour)          load_run of an hour of the node's run, 180,000 states (< 3 s)
  analyze (hour)       with --analyze: analyze of that hour (< 10 s)
  study case           a dynamic case of the paper's lift, CPU against its stepping (<= 1.2x)
  first start          crane-dynamics simulate with an empty kernel cache (a temporary
                       XDG_CACHE_HOME), then again with it filled: what setup.sh's compile adds
                       and the first run after it

Usage: python bench/bench_pipeline.py [--no-cold] [--analyze] [--hour FILE] [--periods N]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
PAPER_LIFT = ROOT / "config" / "scenarios" / "paper_lift.yaml"
HOUR_SCENARIO = """\
name: hour_lift
crane: {crane}
start:
  hook_position: [0.0, 0.0, -30.0]
  at_equilibrium: false
step: 0.05
output_period: 0.1
drive:
  mode: hoist_speed
  profile: trapezoid
  peak: 0.006           # m/s: 21 m in an hour
  ramp: 5.0
  distance: 21.0
  settle: 95.0
"""


def timed(action) -> tuple[float, float]:
    """(wall, CPU) seconds of ``action()``."""
    wall, cpu = time.perf_counter(), time.process_time()
    action()
    return time.perf_counter() - wall, time.process_time() - cpu


def best(action, repeats: int = 3) -> tuple[float, float]:
    """The fastest of ``repeats`` runs (the machine's other work only ever adds)."""
    runs = [timed(action) for _ in range(repeats)]
    return min(r[0] for r in runs), min(r[1] for r in runs)


def run_command(args: list[str], env: dict[str, str]) -> float:
    started = time.perf_counter()
    subprocess.run(args, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    return time.perf_counter() - started


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-cold", action="store_true", help="skip the first start (2-4 min)")
    parser.add_argument("--analyze", action="store_true", help="also analyze the hour")
    parser.add_argument("--hour", metavar="FILE", help="keep (or reuse) the node's hour here")
    parser.add_argument("--periods", type=int, default=300, help="node ticks timed")
    args = parser.parse_args()

    import crane_dynamics as cd
    from crane_dynamics.recording import open_scenario_recorder
    from crane_dynamics.recording.reader import load_run
    from crane_dynamics.scenario import load_scenario, run_scenario
    from crane_dynamics.study import evaluate_case, load_study

    scenario = load_scenario(PAPER_LIFT)
    crane = cd.load_crane(scenario.crane_path)
    rows: list[tuple[str, str, str, str, str]] = []

    def row(stage: str, wall: float | str, cpu: float | None, ratio: str, target: str) -> None:
        shown = wall if isinstance(wall, str) else f"{wall:.2f} s"
        rows.append((stage, shown, "" if cpu is None else f"{cpu:.2f} s", ratio, target))
        print(f"  {stage}: {shown} wall" + ("" if cpu is None else f", {cpu:.2f} s CPU"))

    def step_only() -> None:
        for _ in run_scenario(scenario, crane):
            pass

    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        print("timing (the fastest of three where repeated):")
        step_only()  # kernels loaded
        step_wall, step_cpu = best(step_only)
        steps = scenario.steps
        row("step only (paper lift)", step_wall, step_cpu, "1.00", "")

        def step_and_record() -> None:
            with open_scenario_recorder(tmp / "lift.mcap", scenario, crane) as recorder:
                for record in run_scenario(scenario, crane):
                    recorder.record_step(record)

        rec_wall, rec_cpu = best(step_and_record)
        row(
            "step + record (simulate --out)",
            rec_wall,
            rec_cpu,
            f"{rec_cpu / step_cpu:.2f}",
            f"+{rec_wall - step_wall:.2f} s wall, +{rec_cpu - step_cpu:.2f} s CPU (<= +1 s)",
        )

        hour = tmp / "hour_lift.yaml"
        hour.write_text(HOUR_SCENARIO.format(crane=ROOT / "config" / "polar_crane.yaml"))
        hour_scenario = load_scenario(hour)
        simulated = hour_scenario.steps * hour_scenario.step

        def hour_steps() -> None:
            for _ in run_scenario(hour_scenario, crane):
                pass

        hour_step_wall, hour_step_cpu = timed(hour_steps)
        env = dict(os.environ)
        command = [sys.executable, "-m", "crane_dynamics.cli", "simulate", str(hour), "--quiet"]
        plain = run_command([*command, "--csv", ""], env)
        recorded = run_command([*command, "--csv", "", "--out", str(tmp / "hour.mcap")], env)
        row(
            f"hour simulate --out ({simulated:.0f} s, whole process)",
            recorded,
            None,
            f"{recorded / hour_step_wall:.2f}",
            f"{simulated / recorded:.0f}x real time (>= 500x); without --out {plain:.1f} s, "
            f"its steps alone {hour_step_wall:.1f} s",
        )

        import bench_recording

        base, _, calls = bench_recording.overhead(args.periods, tmp, background=True, paced=True)
        row(
            "node tick, recorder's share",
            f"{calls:.3f} ms",
            None,
            f"{calls / base:.3f}",
            f"{100 * calls / base:.1f} % of a {base:.2f} ms tick (< 5 %)",
        )

        node_hour = Path(args.hour) if args.hour else tmp / "node_hour.mcap"
        if not node_hour.exists():
            seconds = bench_recording.write_hour(node_hour, 180_000)
            print(
                f"  (the node's hour written in {seconds:.1f} s, {node_hour.stat().st_size / 1e6:.0f} MB)"
            )
        load_run(node_hour)  # the page cache warm, as after a recording
        load_wall, load_cpu = best(lambda: load_run(node_hour), 2)
        per_step = step_cpu / steps
        hour_node_steps = 180_000 * per_step
        row(
            "load (hour of the node, 180,000 states)",
            load_wall,
            load_cpu,
            f"{load_wall / hour_node_steps:.2f}",
            f"< 3 s (against {hour_node_steps:.1f} s of stepping its 180,000 steps)",
        )
        if args.analyze:
            from crane_dynamics.recording.analysis import analyze

            an_wall, an_cpu = timed(lambda: analyze(node_hour, tmp / "analysis", progress=False))
            row("analyze (hour)", an_wall, an_cpu, f"{an_wall / hour_node_steps:.2f}", "< 10 s")

        study = load_study(ROOT / "config" / "studies" / "tolerances.yaml")
        cases = study.cases()[:4]
        evaluate_case(study, cases[0])
        case_cpu = min(timed(lambda c=c: evaluate_case(study, c))[1] for c in cases[1:])
        case_steps = min(
            timed(lambda: [None for _ in run_scenario(study.scenario, study.crane)])[1]
            for _ in range(3)
        )
        row(
            "study case (paper lift, dynamic)",
            case_cpu,
            case_cpu,
            f"{case_cpu / case_steps:.2f}",
            f"<= 1.2x its stepping ({case_steps:.2f} s CPU)",
        )

        if not args.no_cold:
            cache = tmp / "xdg_cache"
            cache.mkdir()
            cold_env = dict(os.environ, XDG_CACHE_HOME=str(cache))
            cold_env.pop("NUMBA_CACHE_DIR", None)
            first = [sys.executable, "-m", "crane_dynamics.cli", "simulate", str(PAPER_LIFT)]
            first += ["--quiet", "--csv", ""]
            cold = run_command(first, cold_env)
            warm = run_command(first, cold_env)
            row(
                "first start, empty kernel cache",
                cold,
                None,
                f"{cold / step_wall:.1f}",
                f"compiling adds {cold - warm:.0f} s: done by setup.sh",
            )
            row("first start after setup (cache filled)", warm, None, f"{warm / step_wall:.1f}", "")

    width = [
        max(len(r[i]) for r in rows + [("stage", "wall", "CPU", "x step", "")]) for i in range(4)
    ]
    print()
    print(
        f"{'stage':<{width[0]}}  {'wall':>{width[1]}}  {'CPU':>{width[2]}}  {'x step':>{width[3]}}  target / note"
    )
    for stage, wall, cpu, ratio, target in rows:
        print(
            f"{stage:<{width[0]}}  {wall:>{width[1]}}  {cpu:>{width[2]}}  {ratio:>{width[3]}}  {target}"
        )
    print(
        f"\n'x step': the stage's time over the bare step's of the same run (CPU where given); one "
        f"paper-lift step costs {1e6 * step_cpu / steps:.0f} us CPU here."
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
