"""The work-precision frontier of the integrator options (crane_dynamics.model.integrator).

For each case (the polar crane of config/polar_crane.yaml):
  - ``swing1``, ``swing98``: the free swing, block released at rest at (0.05, 0.02, -30) m
    (off the plumb line, so it swings), drum held, eta = 1 and 0.98, 60 s;
  - ``hoist1``, ``hoist98``: the trapezoidal hoist from rest at the equilibrium under
    (0, 0, -30): drum speed 0 -> 0.46 rad/s over 5 s, held to 25 s, down to 0 at 30 s, 60 s;
  - ``estop``: the elastic emergency stop (config/scenarios/emergency_stop.yaml with
    rope.axial_stiffness 5.9e7 N, the brake at 30 s), to 33 s;
it runs a converged reference (``rattle`` at dt 1e-4 s; its own convergence shown against
2e-4 s), then every option: ``rattle`` at several dt, ``substeps`` and ``suzuki`` with a fixed
count at the outer dt (0.02 s; the stop at its scenario's 0.05 s), and the sized default
(``auto``) at several accuracies. For each it prints the largest hook position error (m)
and orientation error (rad) against the reference at the outer steps, the error estimate
the states report at the end (a bound: it must be at least the error at every sample), the
dynamic factor (the stop; from each state's peak span tensions over its internal steps, so
that a peak between two outer steps counts), and the CPU time per simulated second, and writes the frontier as a log-log PNG
(error against CPU per simulated second). Then the real-time factor of the default at
dt 0.02 s (the free swing, eta = 1, and the hoist at the crane's eta 0.98), best of a few runs
on one core, interleaved with ``rattle``.

Usage: python bench/bench_accuracy.py [--cases swing1,hoist98] [--png out/accuracy.png]
(about 5-10 minutes on a loaded two-core machine).
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import math
import time
from pathlib import Path

import numpy as np

import crane_dynamics as cd
from crane_dynamics.recording.analysis import braking_summary
from crane_dynamics.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = 0.02  # s between compared states
REFERENCE_DT = 1e-4
CASES = ("swing1", "swing98", "hoist1", "hoist98", "estop")


def hoist_speed(t: float) -> float:
    """The trapezoidal drum speed (rad/s) of the hoist cases."""
    if t <= 5.0:
        return 0.46 * t / 5.0
    if t <= 25.0:
        return 0.46
    if t <= 30.0:
        return 0.46 * (30.0 - t) / 5.0
    return 0.0


@dataclasses.dataclass
class Case:
    crane: cd.Crane
    start: dict
    speed: object
    duration: float
    stop: float | None = None
    outer: float = 0.02  # the outer step the options are compared at


def case(name: str) -> Case:
    crane = cd.load_crane(ROOT / "config" / "polar_crane.yaml")
    if name.startswith("swing") or name.startswith("hoist"):
        crane = dataclasses.replace(crane, efficiency=1.0 if name.endswith("1") else 0.98)
    if name.startswith("swing"):
        return Case(crane, {"hook_position": [0.05, 0.02, -30.0]}, lambda t: 0.0, 60.0)
    if name.startswith("hoist"):
        start = {"hook_position": [0.0, 0.0, -30.0], "at_equilibrium": True}
        return Case(crane, start, hoist_speed, 60.0)
    scenario = load_scenario(ROOT / "config" / "scenarios" / "emergency_stop.yaml")
    crane = dataclasses.replace(crane, rope=dataclasses.replace(crane.rope, axial_stiffness=5.9e7))
    start = {"hook_position": scenario.hook_position, "at_equilibrium": True}
    return Case(crane, start, scenario.drive.profile.speed, 33.0, 30.0, scenario.step)


def run(c: Case, integrator: str, dt: float, count: int | None = None, accuracy: float = 1e-4):
    """One run: the sampled hook positions, orientations, estimates; CPU per simulated s."""
    sim = cd.Simulator(c.crane, track_equilibrium=False, integrator=integrator, accuracy=accuracy)
    if count is not None:
        sim._integrator.fixed = count
    state = sim.reset(**c.start)
    steps = int(round(c.duration / dt))
    every = max(1, int(round(SAMPLE / dt))) if c.stop is None else 1
    rows = [(0.0, state.hook_position, state.hook_orientation, 0.0, 0.0, state.span_tensions)]
    internal = 0
    gc.collect()
    gc.disable()
    start = time.process_time()
    for k in range(1, steps + 1):
        if c.stop is not None and abs((k - 1) * dt - c.stop) < 0.5 * dt:
            sim.emergency_stop()
        state = sim.step(c.speed(k * dt), dt)
        internal += state.internal_steps
        if k % every == 0:
            rows.append(
                (
                    k * dt,
                    state.hook_position,
                    state.hook_orientation,
                    state.error_estimate,
                    state.orientation_error_estimate,
                    state.peak_span_tensions if c.stop is not None else None,
                )
            )
    cpu = time.process_time() - start
    gc.enable()
    out = {
        "t": np.array([r[0] for r in rows]),
        "pos": np.array([r[1] for r in rows]),
        "ori": np.array([r[2] for r in rows]),
        "est": np.array([r[3] for r in rows]),
        "est_angle": np.array([r[4] for r in rows]),
        "cpu": cpu / c.duration,
        "internal": internal / steps,
        "rope": abs(state.rope_length_error),
    }
    if c.stop is not None:
        summary = braking_summary(
            c.crane, c.stop, out["t"], out["pos"][:, 2], np.array([r[5] for r in rows])
        )
        out["df"] = summary.dynamic_factor if summary is not None else math.nan
    return out


def angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The angles (rad) between unit quaternions (x, y, z, w), row by row."""
    w = np.abs(np.sum(a * b, axis=1))
    vector = a[:, 3:4] * b[:, :3] - b[:, 3:4] * a[:, :3] - np.cross(a[:, :3], b[:, :3])
    return 2.0 * np.arctan2(np.linalg.norm(vector, axis=1), w)


def errors(res: dict, ref: dict) -> tuple[float, float, bool]:
    """Largest position (m) and orientation (rad) error at res's samples, and whether the
    estimate bounded both at every sample."""
    index = np.searchsorted(ref["t"], res["t"] - 1e-9)
    position = np.linalg.norm(res["pos"] - ref["pos"][index], axis=1)
    orientation = angle(res["ori"], ref["ori"][index])
    bounded = bool(
        np.all(position <= res["est"] + 1e-9) and np.all(orientation <= res["est_angle"] + 1e-9)
    )
    return float(position.max()), float(orientation.max()), bounded


def options(c: Case) -> list[tuple[str, str, float, int | None, float]]:
    """(label, integrator, dt, fixed count, accuracy) of every option compared."""
    outer = c.outer
    out = [(f"rattle dt {dt:g}", "rattle", dt, None, 1e-4) for dt in (0.001, 0.0025, 0.005)]
    out += [(f"rattle dt {dt:g}", "rattle", dt, None, 1e-4) for dt in (0.01, 0.02, 0.05)]
    out = [o for o in out if o[2] <= outer + 1e-12]
    counts = (2, 4, 8) if c.stop is None else (5, 10, 25, 50)
    out += [(f"substeps {n} x {outer / n:g}", "substeps", outer, n, 1e-4) for n in counts]
    if c.crane.rope.axial_stiffness == math.inf:
        out += [(f"suzuki {n} x 5 stages", "suzuki", outer, n, 1e-4) for n in (1, 2)]
    out += [(f"auto, accuracy {a:g} m", "auto", outer, None, a) for a in (1e-3, 1e-4, 1e-5)]
    return out


def frontier(names: tuple[str, ...], png: Path | None) -> None:
    print(
        f"{'case':<8} {'option':<28} {'position':>10} {'orient.':>10} {'estimate':>10} "
        f"{'bound':>5} {'steps':>6} {'CPU/s':>8}  extra"
    )
    print(f"{'':<8} {'':<28} {'m':>10} {'rad':>10} {'m':>10} {'':>5} {'/outer':>6} {'ms':>8}")
    curves: dict[str, list[tuple[str, float, float]]] = {}
    for name in names:
        c = case(name)
        ref = run(c, "rattle", REFERENCE_DT)
        check = run(c, "rattle", 2 * REFERENCE_DT)
        p, o, _ = errors(check, ref)
        extra = f"df {check['df']:.5f} vs {ref['df']:.5f}" if "df" in ref else ""
        print(
            f"{name:<8} {'reference 2e-4 vs 1e-4':<28} {p:10.2e} {o:10.2e} {'':>10} {'':>5} "
            f"{'':>6} {check['cpu'] * 1e3:8.2f}  {extra}",
            flush=True,
        )
        for label, integrator, dt, count, accuracy in options(c):
            res = run(c, integrator, dt, count, accuracy)
            p, o, bounded = errors(res, ref)
            estimate = res["est"][-1]
            extra = f"rope {res['rope']:.1e}"
            if "df" in res:
                df_error = abs(res["df"] - ref["df"]) / (ref["df"] - 1.0)
                extra += f" df {res['df']:.5f} ({df_error:.1%} of DF-1)"
            mark = "-" if not np.isfinite(estimate) else ("yes" if bounded else "NO")
            print(
                f"{name:<8} {label:<28} {p:10.2e} {o:10.2e} {estimate:10.2e} {mark:>5} "
                f"{res['internal']:6.1f} {res['cpu'] * 1e3:8.2f}  {extra}",
                flush=True,
            )
            family = label.split(" ")[0].rstrip(",")
            curves.setdefault(f"{name} {family}", []).append((label, res["cpu"], p))
    cheapest(curves)
    if png is not None:
        plot(curves, png)


def cheapest(curves: dict) -> None:
    """For each error level from 1 mm to 0.01 mm: the cheapest option that meets it, beside
    the cheapest single step (``rattle`` at some dt)."""
    print("\ncheapest option per error level (CPU ms per simulated second):")
    for name in sorted({key.split(" ")[0] for key in curves}):
        points = [p for key, ps in curves.items() if key.split(" ")[0] == name for p in ps]
        single = [p for p in points if p[0].startswith("rattle")]
        for level in (1e-3, 3e-4, 1e-4, 3e-5, 1e-5):
            best = min((p for p in points if p[2] <= level), key=lambda p: p[1], default=None)
            plain = min((p for p in single if p[2] <= level), key=lambda p: p[1], default=None)
            text = "none" if best is None else f"{best[0]} ({best[1] * 1e3:.2f})"
            other = "none" if plain is None else f"{plain[0]} ({plain[1] * 1e3:.2f})"
            print(f"  {name:<8} <= {level:7.0e} m: {text:<36} single step: {other}")


def plot(curves: dict, png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = sorted({key.split(" ")[0] for key in curves})
    fig, axes = plt.subplots(1, len(cases), figsize=(5 * len(cases), 4.5), squeeze=False)
    for ax, name in zip(axes[0], cases, strict=True):
        for key, points in curves.items():
            if key.split(" ")[0] != name:
                continue
            cpu = [p[1] * 1e3 for p in points]
            error = [max(p[2], 1e-12) for p in points]
            ax.loglog(cpu, error, "o-", label=key.split(" ", 1)[1])
        ax.axhline(1e-4, color="grey", lw=0.8, ls="--")
        ax.set_title(name)
        ax.set_xlabel("CPU per simulated second (ms)")
        ax.set_ylabel("largest hook position error (m)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=120)
    print(f"frontier plot: {png}")


def real_time(repeats: int) -> None:
    """Real-time factor at dt 0.02 s, default integrator against rattle, interleaved."""
    for name in ("swing1", "hoist98"):
        c = case(name)
        best: dict[str, float] = {}
        for _ in range(repeats):
            for integrator in ("rattle", "auto"):
                sim = cd.Simulator(c.crane, track_equilibrium=False, integrator=integrator)
                sim.reset(**c.start)
                sim.step(0.0, 0.02)
                gc.collect()
                gc.disable()
                start = time.perf_counter()
                for k in range(1, 1501):
                    sim.step(c.speed(k * 0.02), 0.02)
                wall = time.perf_counter() - start
                gc.enable()
                best[integrator] = min(best.get(integrator, math.inf), wall)
        for integrator, wall in best.items():
            print(
                f"{name}: {integrator:<6} dt 0.02 s: {30.0 / wall:7.0f}x real time "
                f"({wall / 1500 * 1e6:.1f} us a step; best of {repeats})"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default=",".join(CASES))
    parser.add_argument("--png", default=str(ROOT / "out" / "bench_accuracy.png"))
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-frontier", action="store_true")
    args = parser.parse_args()
    if not args.no_frontier:
        frontier(tuple(args.cases.split(",")), Path(args.png) if args.png else None)
    real_time(args.repeats)
    print("(a shared, loaded machine: the real-time factors are lower bounds of a quiet one's)")


if __name__ == "__main__":
    main()
