"""Property-based fuzzing (hypothesis) of every input the tools read: crane files, scenarios,
command-line options and MCAP bytes. The property is always the same: one clean line (a
documented exception: ConfigError, RecordingError, or argparse's exit 2) or a correct result,
never another exception, a hang or a NaN. Example counts are bounded so the suite stays fast;
the seed is fixed (derandomize) so a failure reproduces."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from conftest import REPO, missing

pytest.importorskip("hypothesis", reason=missing("hypothesis"))

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import crane_dynamics as cd
from crane_dynamics.errors import ConfigError, CraneError, RecordingError
from crane_dynamics.model.yaml_source import YamlSourceError, parse_yaml
from crane_dynamics.scenario import load_scenario

pytestmark = pytest.mark.slow

CRANE_TEXT = (REPO / "config" / "polar_crane.yaml").read_text(encoding="utf-8")
CRANE_RAW = yaml.safe_load(CRANE_TEXT)
FUZZ = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.floats(allow_nan=True), max_size=4),
)


def _paths(value: object, prefix: tuple[object, ...] = ()) -> list[tuple[object, ...]]:
    """Every key path of a nested YAML value."""
    out = [prefix]
    if isinstance(value, dict):
        for key, item in value.items():
            out += _paths(item, (*prefix, key))
    elif isinstance(value, list):
        for index, item in enumerate(value):
            out += _paths(item, (*prefix, index))
    return out


CRANE_PATHS = [p for p in _paths(CRANE_RAW) if p]


def _replace(value: object, path: tuple[object, ...], new: object) -> object:
    if not path:
        return new
    head, *rest = path
    if isinstance(value, dict):
        copy = dict(value)
        copy[head] = _replace(copy[head], tuple(rest), new)
        return copy
    assert isinstance(value, list)
    copy_list = list(value)
    copy_list[head] = _replace(copy_list[head], tuple(rest), new)  # type: ignore[index]
    return copy_list


@FUZZ
@given(path=st.sampled_from(CRANE_PATHS), value=scalars)
def test_any_single_field_change_of_a_crane_is_accepted_or_one_line(
    tmp_path_factory, path, value
) -> None:
    target = tmp_path_factory.mktemp("crane") / "crane.yaml"
    target.write_text(yaml.safe_dump(_replace(CRANE_RAW, path, value)))
    try:
        crane = cd.load_crane(target)
    except ConfigError as exc:
        assert "\n" not in str(exc) and str(target) in str(exc)
        return
    assert 0.0 < crane.efficiency <= 1.0 and math.isfinite(crane.total_mass)


@FUZZ
@given(data=st.binary(max_size=400))
def test_any_bytes_as_a_crane_file_are_one_line(tmp_path_factory, data: bytes) -> None:
    target = tmp_path_factory.mktemp("bytes") / "crane.yaml"
    target.write_bytes(data)
    with pytest.raises(ConfigError) as info:
        cd.load_crane(target)
    assert "\n" not in str(info.value)


@FUZZ
@given(text=st.text(alphabet="[]{}:,&*!- \nab1.#'\"", max_size=120))
def test_any_yaml_text_parses_or_is_refused_in_one_line(text: str) -> None:
    try:
        parse_yaml(text)
    except YamlSourceError as exc:
        assert "\n" not in str(exc)


drive = st.fixed_dictionaries(
    {
        "mode": st.sampled_from(["drum_speed", "hoist_speed", "hook_height", "x", None]),
        "profile": st.sampled_from(["trapezoid", "points", "spline"]),
        "peak": scalars,
        "ramp": scalars,
        "distance": scalars,
        "settle": scalars,
        "points": st.one_of(scalars, st.lists(st.lists(scalars, max_size=3), max_size=4)),
    }
)


@FUZZ
@given(
    step=scalars,
    output_period=scalars,
    drive=drive,
    name=st.one_of(scalars, st.text()),
    hook=st.one_of(st.none(), st.lists(scalars, max_size=4)),
)
def test_any_scenario_is_valid_and_bounded_or_one_line(
    tmp_path_factory, step, output_period, drive, name, hook
) -> None:
    target = tmp_path_factory.mktemp("scenario") / "s.yaml"
    raw = {
        "crane": str(REPO / "config" / "polar_crane.yaml"),
        "step": step,
        "output_period": output_period,
        "drive": drive,
        "name": name,
        "start": {"hook_position": hook},
    }
    target.write_text(yaml.safe_dump(raw))
    try:
        scenario = load_scenario(target)
    except ConfigError as exc:
        assert "\n" not in str(exc)
        return
    assert 0 < scenario.step <= scenario.profile.duration <= 86_400.0
    assert 1 <= scenario.steps <= 20_000_000 and "/" not in scenario.name


@FUZZ
@given(
    trolley=st.one_of(st.none(), scalars, drive),
    bridge=st.one_of(st.none(), scalars, drive),
    stop=scalars,
)
def test_any_travel_section_is_valid_and_bounded_or_one_line(
    tmp_path_factory, trolley, bridge, stop
) -> None:
    target = tmp_path_factory.mktemp("scenario") / "s.yaml"
    raw = {
        "crane": str(REPO / "config" / "polar_crane.yaml"),
        "drive": {"mode": "drum_speed", "profile": "points", "points": [[0, 0], [2.0, 0.5]]},
        "trolley": trolley,
        "bridge": bridge,
        "emergency_stop": stop,
    }
    target.write_text(yaml.safe_dump(raw))
    try:
        scenario = load_scenario(target)
    except ConfigError as exc:
        assert "\n" not in str(exc)
        return
    assert 2.0 <= scenario.duration <= 86_400.0
    assert scenario.emergency_stop is None or 0.0 <= scenario.emergency_stop < scenario.duration


@FUZZ
@given(
    argv=st.lists(
        st.sampled_from(
            [
                "--rate",
                "--delay",
                "--clock",
                "--start-offset",
                "0",
                "-1",
                "nan",
                "inf",
                "1e400",
                "x",
                "2",
            ]
        ),
        max_size=4,
    )
)
def test_any_replay_options_are_parsed_or_refused(argv: list[str], capsys) -> None:
    from crane_dynamics.cli import build_parser

    try:
        args = build_parser().parse_args(["replay", "f.mcap", *argv])
    except SystemExit as exc:
        assert exc.code == 2
        return
    assert args.rate > 0 and math.isfinite(args.rate)
    assert all(v >= 0 and math.isfinite(v) for v in (args.delay, args.clock, args.start_offset))


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    from crane_dynamics.cli import main

    base = tmp_path_factory.mktemp("fuzzrec")
    scenario = base / "s.yaml"
    scenario.write_text(
        yaml.safe_dump(
            {
                "crane": str(REPO / "config" / "polar_crane.yaml"),
                "step": 0.05,
                "output_period": 0.1,
                "start": {"at_equilibrium": True},
                "drive": {
                    "mode": "drum_speed",
                    "peak": 0.9,
                    "ramp": 1.0,
                    "distance": 1.8,
                    "settle": 0.3,
                },
            }
        )
    )
    out = base / "run.mcap"
    assert main(["simulate", str(scenario), "--quiet", "--csv", "", "--out", str(out)]) == 0
    return out.read_bytes()


@settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(data=st.data())
def test_any_damage_to_a_recording_is_a_run_or_one_line(
    recording: bytes, tmp_path_factory, data
) -> None:
    """Cut at any byte, or bytes flipped anywhere: load_run and resimulate read what is
    intact (finite states) or say what is wrong in one line."""
    from crane_dynamics.recording.reader import load_run
    from crane_dynamics.recording.resimulate import resimulate

    blob = bytearray(recording)
    if data.draw(st.booleans(), "cut"):
        blob = blob[: data.draw(st.integers(0, len(blob)), "at")]
    else:
        for _ in range(data.draw(st.integers(1, 4), "flips")):
            index = data.draw(st.integers(0, len(blob) - 1), "index")
            blob[index] ^= data.draw(st.integers(1, 255), "mask")
    path = Path(tmp_path_factory.mktemp("damaged")) / "run.mcap"
    path.write_bytes(bytes(blob))
    try:
        run = load_run(path)
    except RecordingError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc)
        return
    import numpy as np

    assert np.isfinite(run.t).all()
    try:
        resimulate(path)
    except CraneError as exc:
        assert "\n" not in str(exc)
