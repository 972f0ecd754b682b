"""The study's ``lift`` metric on both drive kinds, by statics and by the scenario.

References the model does not compute: a prescribed-height scenario lifts the hook by the
profile's distance; a drum-driven one by the rope the duplex drum winds over the falls,
``2 r theta / n`` (r the drum's pitch radius, n = 12 falls, the helix's lead adding 1e-5).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from crane_dynamics.drive import DriveKind
from crane_dynamics.study import evaluate_case, load_study

pytestmark: list[pytest.MarkDecorator] = []

REPO = Path(__file__).resolve().parents[1]
CRANE = REPO / "config" / "polar_crane.yaml"
DRUM_RADIUS = 0.65  # m, config/polar_crane.yaml
FALLS = 12


def study_of(tmp_path: Path, mode: str, distance: float, evaluate: str) -> object:
    peak = 0.1 if mode != "drum_speed" else 0.6
    (tmp_path / "lift.yaml").write_text(
        f"crane: {CRANE}\nstart: {{hook_position: [0, 0, -30], at_equilibrium: true}}\n"
        "step: 0.05\noutput_period: 0.1\n"
        f"drive: {{mode: {mode}, profile: trapezoid, peak: {peak}, ramp: 1.0, "
        f"distance: {distance}, settle: 0.5}}\n",
        encoding="utf-8",
    )
    (tmp_path / "study.yaml").write_text(
        f"name: lift_{mode}\nscenario: lift.yaml\nevaluate: {evaluate}\nstatics_step: 0.1\n"
        "metrics: [lift, peak_tension, static_deviation_per_10m]\n"
        "grid:\n  parameters:\n    - {field: efficiency, values: [0.98]}\n",
        encoding="utf-8",
    )
    return load_study(tmp_path / "study.yaml")


@pytest.mark.parametrize("mode", ["hook_height", "hoist_speed"])
def test_the_statics_lift_of_a_prescribed_height_is_its_distance(tmp_path, mode):
    """The statics walk the hook's height, in metres, over the whole lift (not the drum's
    angle in radians)."""
    study = study_of(tmp_path, mode, 0.5, "statics")
    assert study.scenario.mode is DriveKind.HOOK_HEIGHT
    row = evaluate_case(study, study.nominal_case())
    assert row["status"] == "ok", row["message"]
    assert row["lift"] == pytest.approx(0.5, abs=1e-6)


def test_the_statics_lift_of_a_drum_drive_is_the_rope_wound_over_the_falls(tmp_path):
    theta = 3.0  # rad of drum
    study = study_of(tmp_path, "drum_speed", theta, "statics")
    assert study.scenario.mode is DriveKind.DRUM_SPEED
    row = evaluate_case(study, study.nominal_case())
    assert row["status"] == "ok", row["message"]
    assert row["lift"] == pytest.approx(2 * DRUM_RADIUS * theta / FALLS, rel=0.01)


@pytest.mark.parametrize(("mode", "distance"), [("hook_height", 0.3), ("drum_speed", 2.0)])
def test_the_scenario_lift_matches_the_statics_lift(tmp_path, mode, distance):
    """Run dynamically, the lift (the highest rise of the centroid) is the statics' within the
    block's bounce on its ropes (the rigid rope: within 1 mm)."""
    statics = evaluate_case(*_nominal(study_of(tmp_path, mode, distance, "statics")))
    (tmp_path / "dyn").mkdir()
    dynamic = evaluate_case(*_nominal(study_of(tmp_path / "dyn", mode, distance, "scenario")))
    assert dynamic["status"] == "ok", dynamic["message"]
    assert dynamic["lift"] == pytest.approx(statics["lift"], abs=1e-3)


def _nominal(study: object) -> tuple[object, object]:
    return study, study.nominal_case()  # type: ignore[attr-defined]
