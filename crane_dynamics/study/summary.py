"""A study's summary: exceedance probability with its confidence interval, sensitivity, plots.

For a Monte Carlo: the probability that the requirement's metric exceeds its limit (by default
the static deviation per 10 m against 5 mm), estimated over the cases that ran to the end
(``status = ok``), with its standard error sqrt(p (1 - p) / n) and the Wilson 95 % interval
(scipy), which stays meaningful when no case exceeds; the parameters ranked by the Spearman
rank correlation of each with the metric (scipy), with SALib's RBD-FAST first-order index beside
it when there are enough cases; histograms of the metrics. For a grid: each scalar metric over
the grid (a line for one parameter, a map for two, one scatter per parameter beyond).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from crane_dynamics.study.config import Study
from crane_dynamics.study.metrics import METRICS

SALIB_MIN_CASES = 60  # RBD-FAST's first-order indices need tens of cases per harmonic
SHOWN_PARAMETERS = 10  # parameters listed in the printed ranking (all in summary.json)
PLOTTED_PARAMETERS = 15  # bars in sensitivity.png


def _display_unit(name: str) -> tuple[float, str]:
    """The factor and unit a metric is printed in: mm for deviations, kN for forces."""
    if name == "lift":
        return 1.0, "m"
    unit = METRICS[name].unit
    return {"m": (1e3, "mm"), "N": (1e-3, "kN")}.get(unit, (1.0, unit))


@dataclass(frozen=True)
class Exceedance:
    """P(metric > limit) over ``n`` cases: ``k`` exceed; standard error and Wilson 95 % CI."""

    metric: str
    limit: float
    n: int
    k: int
    probability: float
    standard_error: float
    ci_low: float
    ci_high: float


@dataclass(frozen=True)
class Sensitivity:
    """One parameter's influence on the requirement's metric."""

    column: str
    spearman: float
    p_value: float
    rbd_fast_s1: float = math.nan


@dataclass(frozen=True)
class StudySummary:
    name: str
    kind: str
    counts: dict[str, int]
    exceedance: Exceedance | None = None
    sensitivity: tuple[Sensitivity, ...] = ()
    statistics: dict[str, dict[str, float]] = field(default_factory=dict)
    plots: tuple[str, ...] = ()

    def lines(self) -> list[str]:
        counts = ", ".join(f"{n} {status}" for status, n in self.counts.items())
        out = [
            f"study {self.name}: {self.kind.replace('_', ' ')}, "
            f"{sum(self.counts.values())} cases ({counts})"
        ]
        for name, stats in self.statistics.items():
            scale, unit = _display_unit(name)
            out.append(
                f"{name}: median {stats['median'] * scale:.3f} {unit}, 95th percentile "
                f"{stats['p95'] * scale:.3f} {unit}, range [{stats['min'] * scale:.3f}, "
                f"{stats['max'] * scale:.3f}] {unit}"
            )
        e = self.exceedance
        if e is not None:
            scale, unit = _display_unit(e.metric)
            out.append(
                f"P({e.metric} > {e.limit * scale:g} {unit}) = {e.probability:.4f} "
                f"({e.k} of {e.n} cases)"
            )
            out.append(
                f"  95% CI [{e.ci_low:.4f}, {e.ci_high:.4f}] (Wilson), standard error "
                f"{e.standard_error:.4f}"
            )
        if self.sensitivity:
            with_s1 = any(math.isfinite(s.rbd_fast_s1) for s in self.sensitivity)
            s1_note = "; SALib RBD-FAST first-order index S1" if with_s1 else ""
            out.append(
                f"sensitivity of {e.metric if e is not None else ''}, the first "
                f"{min(len(self.sensitivity), SHOWN_PARAMETERS)} of "
                f"{len(self.sensitivity)} varied inputs"
            )
            out.append(f"  (Spearman rank correlation rho and its p-value{s1_note}):")
            shown = self.sensitivity[:SHOWN_PARAMETERS]
            width = max(len(s.column) for s in shown)
            for s in shown:
                s1 = f"  S1 {s.rbd_fast_s1:.3f}" if math.isfinite(s.rbd_fast_s1) else ""
                out.append(f"  {s.column:<{width}}  rho {s.spearman:+.3f}  p {s.p_value:.2g}{s1}")
        for plot in self.plots:
            out.append(f"plot: {plot}")
        return out

    def to_json(self) -> str:
        def clean(value: Any) -> Any:
            if isinstance(value, float) and not math.isfinite(value):
                return None
            if isinstance(value, dict):
                return {k: clean(v) for k, v in value.items()}
            if isinstance(value, (list, tuple)):
                return [clean(v) for v in value]
            return value

        return json.dumps(clean(asdict(self)), indent=2)


def exceedance(values: np.ndarray, limit: float, metric: str = "") -> Exceedance:
    """The estimate of P(value > limit) from independent cases (NaN values are left out)."""
    from scipy.stats import binomtest

    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    n = int(values.size)
    if n == 0:
        return Exceedance(metric, limit, 0, 0, math.nan, math.nan, math.nan, math.nan)
    k = int(np.count_nonzero(values > limit))
    p = k / n
    interval = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    return Exceedance(
        metric,
        limit,
        n,
        k,
        p,
        math.sqrt(p * (1.0 - p) / n),
        float(interval.low),
        float(interval.high),
    )


def sensitivity(inputs: pd.DataFrame, output: np.ndarray, seed: int = 0) -> tuple[Sensitivity, ...]:
    """Parameters ranked by |Spearman rho| with the output; RBD-FAST S1 with enough cases."""
    from scipy.stats import spearmanr

    output = np.asarray(output, dtype=float)
    keep = np.isfinite(output)
    varied = [c for c in inputs.columns if np.ptp(inputs[c].to_numpy()[keep]) > 0.0]
    if keep.sum() < 3 or not varied or np.ptp(output[keep]) == 0.0:
        return ()
    x = inputs[varied].to_numpy(dtype=float)[keep]
    y = output[keep]
    s1 = [math.nan] * len(varied)
    if len(y) >= SALIB_MIN_CASES:
        from SALib.analyze import rbd_fast

        problem = {
            "num_vars": len(varied),
            "names": varied,
            "bounds": [[float(x[:, j].min()), float(x[:, j].max())] for j in range(len(varied))],
        }
        s1 = [float(v) for v in rbd_fast.analyze(problem, x, y, seed=seed)["S1"]]
    ranked = []
    for j, column in enumerate(varied):
        rho, p_value = spearmanr(x[:, j], y)
        ranked.append(Sensitivity(column, float(rho), float(p_value), s1[j]))
    ranked.sort(key=lambda s: -abs(s.spearman))
    return tuple(ranked)


def _statistics(frame: pd.DataFrame, metrics: list[str]) -> dict[str, dict[str, float]]:
    stats = {}
    for name in metrics:
        values = frame[name].to_numpy(dtype=float)
        values = values[np.isfinite(values)]
        if values.size:
            stats[name] = {
                "median": float(np.median(values)),
                "p95": float(np.percentile(values, 95)),
                "min": float(values.min()),
                "max": float(values.max()),
            }
    return stats


def _scaled(name: str, values: np.ndarray) -> tuple[np.ndarray, str]:
    scale, unit = _display_unit(name)
    return values * scale, f"{name} ({unit})"


def _plot_monte_carlo(
    study: Study, ok: pd.DataFrame, metrics: list[str], ranked: tuple[Sensitivity, ...], out: Path
) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    # The lift is the scenario's input in hoist-speed mode: not a distribution worth a plot.
    shown = [m for m in metrics if m != "lift" and np.isfinite(ok[m].to_numpy(dtype=float)).any()]
    if shown:
        cols = min(3, len(shown))
        rows = math.ceil(len(shown) / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
        for ax, name in zip(axes.flat, shown):
            values, label = _scaled(name, ok[name].to_numpy(dtype=float))
            ax.hist(values[np.isfinite(values)], bins="auto", color="tab:blue", alpha=0.8)
            if name == study.requirement_metric:
                limit, _ = _scaled(name, np.array([study.requirement_limit]))
                ax.axvline(limit[0], color="tab:red", linestyle="--", label="limit")
                ax.legend()
            ax.set_xlabel(label)
            ax.set_ylabel("cases")
        for ax in list(axes.flat)[len(shown) :]:
            ax.set_visible(False)
        fig.suptitle(f"{study.name}: {len(ok)} cases")
        fig.tight_layout()
        fig.savefig(out / "distributions.png", dpi=110)
        plt.close(fig)
        paths.append(str(out / "distributions.png"))
    if ranked:
        top = ranked[:PLOTTED_PARAMETERS]
        fig, ax = plt.subplots(figsize=(7.0, 0.4 * len(top) + 1.4))
        labels = [s.column for s in top][::-1]
        values = [s.spearman for s in top][::-1]
        ax.barh(labels, values, color=["tab:red" if v > 0 else "tab:blue" for v in values])
        ax.axvline(0.0, color="black", linewidth=0.8)
        ax.set_xlim(-1, 1)
        ax.set_xlabel(f"Spearman rank correlation with {study.requirement_metric}")
        ax.set_title(
            f"{study.name}: the {len(top)} most influential of {len(ranked)} inputs, "
            f"{len(ok)} cases",
            fontsize=10,
        )
        fig.tight_layout()
        fig.savefig(out / "sensitivity.png", dpi=110)
        plt.close(fig)
        paths.append(str(out / "sensitivity.png"))
    return paths


def _plot_grid(study: Study, frame: pd.DataFrame, metrics: list[str], out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = list(study.input_columns)
    varied = [c for c in columns if frame[c].nunique() > 1] or columns[:1]
    paths = []
    for name in metrics:
        values, label = _scaled(name, frame[name].to_numpy(dtype=float))
        if not np.isfinite(values).any():
            continue
        if len(varied) == 2:
            table = pd.DataFrame(
                {"x": frame[varied[0]], "y": frame[varied[1]], "v": values}
            ).pivot_table(index="y", columns="x", values="v")
            fig, ax = plt.subplots(figsize=(6.0, 4.5))
            mesh = ax.pcolormesh(table.columns, table.index, table.to_numpy(), shading="nearest")
            fig.colorbar(mesh, ax=ax, label=label)
            ax.set_xlabel(varied[0])
            ax.set_ylabel(varied[1])
        else:
            fig, axes = plt.subplots(
                1, len(varied), figsize=(4.5 * len(varied), 3.5), squeeze=False
            )
            for ax, column in zip(axes.flat, varied):
                order = np.argsort(frame[column].to_numpy(), kind="stable")
                style = "o-" if len(varied) == 1 else "o"
                ax.plot(frame[column].to_numpy()[order], values[order], style)
                ax.set_xlabel(column)
                ax.set_ylabel(label)
                ax.grid(True, alpha=0.3)
        ax.set_title(f"{study.name}: {name}")
        fig.tight_layout()
        path = out / f"grid_{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(str(path))
    return paths


def summarize(study: Study, frame: pd.DataFrame, out: str | Path | None = None) -> StudySummary:
    """The summary of a study's rows; with ``out``, also its plots and summary.json there."""
    counts = {status: int(n) for status, n in frame["status"].value_counts().sort_index().items()}
    ok = frame[frame["status"] == "ok"]
    metrics = [
        m
        for m in study.metrics
        if METRICS[m].scalar and np.isfinite(frame[m].to_numpy(dtype=float)).any()
    ]
    stats = _statistics(ok, metrics)
    result_exceedance = None
    ranked: tuple[Sensitivity, ...] = ()
    if study.kind == "monte_carlo":
        result_exceedance = exceedance(
            ok[study.requirement_metric].to_numpy(dtype=float),
            study.requirement_limit,
            study.requirement_metric,
        )
        ranked = sensitivity(
            ok[list(study.input_columns)],
            ok[study.requirement_metric].to_numpy(dtype=float),
            study.seed,
        )
    plots: list[str] = []
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        if study.kind == "monte_carlo":
            plots = _plot_monte_carlo(study, ok, metrics, ranked, out)
        else:
            plots = _plot_grid(study, frame, metrics, out)
    summary = StudySummary(
        study.name, study.kind, counts, result_exceedance, ranked, stats, tuple(plots)
    )
    if out is not None:
        (Path(out) / "summary.json").write_text(summary.to_json(), encoding="utf-8")
        (Path(out) / "summary.txt").write_text("\n".join(summary.lines()) + "\n", encoding="utf-8")
    return summary
