"""The analysis figures of a run, after the paper's Figs. 12-19, as PNG files (matplotlib Agg).

=================================  ==========================================================
file                               content
=================================  ==========================================================
``fig12_fore_aft.png``             hook x (fore-aft) against hoisting height, dynamic/static
``fig13_lateral.png``              hook y (right-and-left) against hoisting height
``fig14_pulley_speeds.png``        every pulley's angular speed against time
``fig15_equaliser_pulley.png``     the equaliser pulley's angular speed (pulley 6 for the
                                   example crane: the one whose speed stays smallest)
``fig16_drum_tensions.png``        the tensions of the two spans that end on the drum
``fig17_drum_entry_angles.png``    the orientation angles of the rope entries on the drum
``fig18_slack_angle.png``          slack-side tangent-point orientation angle of ``--pulley``
``fig19_tight_angle.png``          tight-side orientation angle of ``--pulley``
``travel_motion.png``              the trolley's position and speed, the bridge's angle and
                                   speed, against time
``swing_trolley_frame.png``        the swing angles in the trolley frame (along and across
                                   the bridge) against time
``tension_peaks.png``              every span's tension against time, its peak in each
                                   segment marked, and the emergency stops' times
=================================  ==========================================================

The static curves of Figs. 18-19 are passed in (:class:`StaticCurves`, computed by
:func:`crane_dynamics.recording.analysis.static_tangent_angles`), and so are the swing angles,
the stops' times of the last three figures and the run's segments
(:mod:`crane_dynamics.recording.analysis`): this module only draws. Lines break between
segments (a reset, a load change): each is drawn on its own, never joined to the next.
Angles are shown in degrees in [-90, 270).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from crane_dynamics.recording.errors import RecordingError
from crane_dynamics.recording.reader import Run


@dataclass(frozen=True)
class StaticCurves:
    """The static equilibrium's tangent-point angles of one pulley against hoisting height."""

    heights: np.ndarray
    slack: np.ndarray
    tight: np.ndarray


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def equaliser_pulley(run: Run) -> str:
    """The pulley whose angular speed has the smallest RMS over the run (the equaliser)."""
    if not run.pulley_ids or len(run) == 0:
        raise RecordingError(run.path, "has no pulleys or no states")
    rms = np.sqrt(np.nanmean(np.square(run.pulley_speeds), axis=0))
    return run.pulley_ids[int(np.argmin(rms))]


def drum_spans(run: Run) -> list[str]:
    """The spans with one end on the drum, in drum-end order."""
    out = []
    for end in run.drum_ends:
        for span in run.span_names:
            if span.startswith(f"{end}-") or span.endswith(f"-{end}"):
                out.append(span)
    return out


# Per curve: 1000 min-max pairs, more than the figures' pixel columns (7 in at 110 dpi: 770),
# so every column is drawn with its extremes; a tenth of the drawing time of 8000 points.
MAX_POINTS = 2000


def _thin(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Min-max decimation for drawing: per bucket of samples keep its lowest and highest
    point (in time order), so peaks and oscillation envelopes stay exactly as drawn in full."""
    return _thin_to(x, y, MAX_POINTS)


def _thin_to(x: np.ndarray, y: np.ndarray, points: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_thin` to at most ``points`` points."""
    n = int(x.size)
    if n <= points:
        return x, y
    buckets = points // 2
    size = -(-n // buckets)
    pad = buckets * size - n
    filled = np.concatenate([y, np.full(pad, np.nan)]) if pad else y
    blocks = filled.reshape(buckets, size)
    valid = ~np.all(np.isnan(blocks), axis=1)
    safe = np.where(np.isnan(blocks), 0.0, blocks)
    lo = np.argmin(np.where(np.isnan(blocks), np.inf, safe), axis=1)
    hi = np.argmax(np.where(np.isnan(blocks), -np.inf, safe), axis=1)
    base = np.arange(buckets) * size
    idx = np.sort(np.concatenate([(base + lo)[valid], (base + hi)[valid]]))
    idx = idx[idx < n]
    return x[idx], y[idx]


def _curve(
    x: np.ndarray, y: np.ndarray, segments: Sequence[tuple[int, int]] | None
) -> tuple[np.ndarray, np.ndarray]:
    """The points to draw: each segment ``(start, stop)`` thinned on its own (its share of
    MAX_POINTS), a NaN between segments so that matplotlib breaks the line there."""
    if not segments or len(segments) < 2:
        return _thin(x, y)
    n = max(1, int(x.size))
    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    for start, stop in segments:
        budget = max(4, MAX_POINTS * (stop - start) // n)
        px, py = _thin_to(x[start:stop], y[start:stop], budget)
        if xs:
            xs.append(np.array([np.nan]))
            ys.append(np.array([np.nan]))
        xs.append(np.asarray(px, dtype=np.float64))
        ys.append(np.asarray(py, dtype=np.float64))
    return np.concatenate(xs), np.concatenate(ys)


def _degrees(angles: np.ndarray) -> np.ndarray:
    """Angles in degrees in [-90, 270), so that 0 and 180 degrees never wrap."""
    return np.asarray((np.degrees(angles) + 90.0) % 360.0 - 90.0, dtype=np.float64)


# Fixed margins (figure fractions) for the 7 x 4 in figures and the 2 x 2 travel figure:
# matplotlib's tight_layout measures every tick label again, a third of a figure's time.
MARGINS = {"left": 0.11, "right": 0.97, "bottom": 0.13, "top": 0.92}
GRID_MARGINS = {"left": 0.09, "right": 0.98, "bottom": 0.09, "top": 0.92, "wspace": 0.3}
# A fixed legend corner: "best" tests every point of every curve against every place.
LEGEND = "upper right"


def _save(plt: Any, fig: Any, path: Path, margins: dict[str, float] = MARGINS) -> Path:
    fig.subplots_adjust(**margins)
    try:
        fig.savefig(path, dpi=110)
    except OSError as exc:
        raise RecordingError(path, f"cannot write plot ({exc.strerror or exc})") from None
    finally:
        plt.close(fig)
    return path


def write_plots(
    run: Run,
    out_dir: str | Path,
    pulley: str | None = None,
    equaliser: str | None = None,
    on_figure: Callable[[Path], None] | None = None,
    static: StaticCurves | None = None,
    segments: Sequence[tuple[int, int]] | None = None,
) -> list[Path]:
    """Write the figures of the module docstring into ``out_dir``; returns their paths.

    ``static``: the static curves of Figs. 18-19 for the chosen pulley (none drawn if None);
    ``segments``: the states ``(start, stop)`` of each segment (None: one)."""
    plt = _pyplot()
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RecordingError(out, f"cannot create the output directory ({exc.strerror})") from None
    if len(run) == 0:
        raise RecordingError(run.path, "has no recorded states to plot")
    eq = equaliser or equaliser_pulley(run)
    chosen = str(pulley) if pulley is not None else eq
    for pid in (eq, chosen):
        if pid not in run.pulley_ids:
            raise RecordingError(
                run.path, f"has no pulley {pid!r} (pulleys: {', '.join(run.pulley_ids)})"
            )
    t = run.time
    lift = run.hoist_height
    written: list[Path] = []

    def curve(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _curve(x, y, segments)

    def done(path: Path) -> None:
        written.append(path)
        if on_figure is not None:
            on_figure(path)

    for axis, name, title in (
        (0, "fig12_fore_aft.png", "fore-and-aft (x)"),
        (1, "fig13_lateral.png", "right-and-left (y)"),
    ):
        fig, ax = plt.subplots(figsize=(7, 4))
        ax.plot(*curve(lift, run.hook_position[:, axis] * 1e3), label="dynamic", lw=1.0)
        ax.plot(
            *curve(lift, run.static_position[:, axis] * 1e3),
            label="static (equilibrium)",
            lw=1.0,
            ls="--",
        )
        ax.set_xlabel("hoisting height (m)")
        ax.set_ylabel(f"hook {title} (mm)")
        ax.set_title(f"Trajectory of the hook block, {title}")
        ax.grid(True, alpha=0.3)
        ax.legend(loc=LEGEND)
        done(_save(plt, fig, out / name))

    fig, ax = plt.subplots(figsize=(7, 4))
    for i, pid in enumerate(run.pulley_ids):
        ax.plot(*curve(t, run.pulley_speeds[:, i]), lw=0.9, label=f"pulley {pid}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("angular speed (rad/s)")
    ax.set_title("Pulley angular speeds")
    ax.grid(True, alpha=0.3)
    ax.legend(loc=LEGEND, ncol=4, fontsize=7)
    done(_save(plt, fig, out / "fig14_pulley_speeds.png"))

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(*curve(t, run.pulley(eq)), lw=1.0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("angular speed (rad/s)")
    ax.set_title(f"Angular speed of the equaliser pulley {eq}")
    ax.grid(True, alpha=0.3)
    done(_save(plt, fig, out / "fig15_equaliser_pulley.png"))

    fig, ax = plt.subplots(figsize=(7, 4))
    for span in drum_spans(run):
        ax.plot(*curve(t, run.tension(span) / 1e3), lw=1.0, label=f"span {span}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("tension (kN)")
    ax.set_title("Rope tensions at the drum")
    ax.grid(True, alpha=0.3)
    ax.legend(loc=LEGEND)
    done(_save(plt, fig, out / "fig16_drum_tensions.png"))

    fig, ax = plt.subplots(figsize=(7, 4))
    for i, end in enumerate(run.drum_ends):
        ax.plot(*curve(t, _degrees(run.drum_entry_angles[:, i])), lw=1.0, label=f"drum end {end}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("orientation angle (deg)")
    ax.set_title("Orientation angles of the rope entries on the drum")
    ax.grid(True, alpha=0.3)
    ax.legend(loc=LEGEND)
    done(_save(plt, fig, out / "fig17_drum_entry_angles.png"))

    empty = np.zeros(0)
    static_h = static.heights if static is not None else empty
    static_slack = static.slack if static is not None else empty
    static_tight = static.tight if static is not None else empty
    for field, name, side, static_angles in (
        ("pulley_slack_angles", "fig18_slack_angle.png", "slack", static_slack),
        ("pulley_tight_angles", "fig19_tight_angle.png", "tight", static_tight),
    ):
        fig, ax = plt.subplots(figsize=(7, 4))
        # Dots, not lines: where the pulley's direction of rotation reverses, the tight and
        # slack sides swap and the angle jumps between the two tangent points.
        ax.plot(
            *curve(lift, _degrees(run.pulley(chosen, field))),
            ls="none",
            marker=".",
            ms=1.5,
            label="dynamic",
        )
        if static_angles.size:
            ax.plot(
                static_h,
                _degrees(static_angles),
                ls="none",
                marker="x",
                ms=4,
                color="C1",
                label=f"static (equilibrium, {static_angles.size} points)",
            )
        ax.set_xlabel("hoisting height (m)")
        ax.set_ylabel("orientation angle (deg)")
        ax.set_title(f"Orientation angle at the {side} side of pulley {chosen}")
        ax.grid(True, alpha=0.3)
        ax.legend(loc=LEGEND)
        done(_save(plt, fig, out / name))
    return written


def write_travel_plots(
    run: Run,
    out_dir: str | Path,
    swing_deg: np.ndarray,
    *,
    stop_times: Sequence[float] = (),
    on_figure: Callable[[Path], None] | None = None,
    segments: Sequence[tuple[int, int]] | None = None,
) -> list[Path]:
    """Write ``travel_motion.png``, ``swing_trolley_frame.png`` and ``tension_peaks.png`` into
    ``out_dir`` (which :func:`write_plots` created); ``swing_deg`` is (n, 2), along and across
    the bridge; ``stop_times`` (s of :attr:`Run.time`) mark the emergency stops; ``segments``
    as for :func:`write_plots`."""
    plt = _pyplot()
    out = Path(out_dir)
    t = run.time
    written: list[Path] = []

    def done(path: Path) -> None:
        written.append(path)
        if on_figure is not None:
            on_figure(path)

    def mark_stop(ax: Any) -> None:
        for k, stop in enumerate(stop_times):
            ax.axvline(stop, color="k", ls=":", lw=1.0, label=None if k else "emergency stop")

    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    for ax, values, label in (
        (axes[0, 0], run.trolley_position, "trolley position (m)"),
        (axes[1, 0], run.trolley_speed, "trolley speed (m/s)"),
        (axes[0, 1], np.degrees(run.bridge_angle), "bridge angle (deg)"),
        (axes[1, 1], np.degrees(run.bridge_speed), "bridge speed (deg/s)"),
    ):
        ax.plot(*_curve(t, values, segments), lw=1.0)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    fig.suptitle("Trolley travel and bridge slewing")
    done(_save(plt, fig, out / "travel_motion.png", GRID_MARGINS))

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(*_curve(t, swing_deg[:, 0], segments), lw=1.0, label="along the bridge (trolley x-z)")
    ax.plot(*_curve(t, swing_deg[:, 1], segments), lw=1.0, label="across the bridge (trolley y-z)")
    mark_stop(ax)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("swing angle (deg)")
    ax.set_title("Swing of the hook block in the trolley frame")
    ax.grid(True, alpha=0.3)
    ax.legend(loc=LEGEND)
    done(_save(plt, fig, out / "swing_trolley_frame.png"))

    fig, ax = plt.subplots(figsize=(7, 4))
    for i, span in enumerate(run.span_names):
        tension = run.span_tensions[:, i] / 1e3
        (line,) = ax.plot(*_curve(t, tension, segments), lw=0.8, label=f"span {span}")
        # Each segment's peak: a load change or a reset starts another lift.
        for start, stop in segments if segments else [(0, t.size)]:
            peak = start + int(np.argmax(tension[start:stop]))
            ax.plot(t[peak], tension[peak], marker="v", color=line.get_color(), ms=5)
    mark_stop(ax)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("tension (kN)")
    ax.set_title("Span tensions and their peaks (triangles)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc=LEGEND, ncol=4, fontsize=7)
    done(_save(plt, fig, out / "tension_peaks.png"))
    return written
