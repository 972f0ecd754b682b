"""Property-based fuzzing (hypothesis) of the Python API's arguments.

The contract (the README's "Python API", ``crane_dynamics/errors.py`` and the Simulator's
docstrings): a bad argument is a ConfigError naming it in one line, a state the model cannot
continue from is a CraneFault that keeps the last good state, and every state returned is
finite where it is dynamic (the tracked static pose may show NaN when no equilibrium exists,
which is documented). No other exception, whatever the argument: None, booleans, numpy
scalars, strings, nested lists, huge or tiny numbers, NaN.
Example counts are bounded so the suite stays fast; the seed is fixed (derandomize).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import REPO, missing

pytest.importorskip("hypothesis", reason=missing("hypothesis"))

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import crane_dynamics as cd
from crane_dynamics.errors import ConfigError, CraneFault

pytestmark = []

FUZZ = settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

# Values a caller might pass where a number is expected: plausible ones (so that the calls also
# succeed and the state is checked), and every kind of wrong one.
plausible = st.floats(min_value=-2.0, max_value=2.0, allow_nan=False)
numbers = st.one_of(
    plausible,
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.sampled_from([np.float32(0.5), np.float64(-0.3), np.int64(1), np.float16(0.02)]),
)
anything = st.one_of(
    numbers,
    st.none(),
    st.booleans(),
    st.sampled_from([np.bool_(True)]),
    st.text(max_size=6),
    st.lists(st.floats(allow_nan=True), max_size=5),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)
steps = st.one_of(st.sampled_from([0.02, 0.05, 0.01, np.float32(0.02)]), anything)
vectors = st.one_of(
    st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(-32.0, -20.0)),
    st.lists(anything, max_size=5),
    anything,
    st.just(np.array([[0.0, 0.0, -30.0]])),
)
quaternions = st.one_of(
    st.none(),
    st.just([0.0, 0.0, 0.0, 1.0]),
    st.tuples(*[st.floats(-1.0, 1.0)] * 4),
    st.lists(anything, max_size=5),
    anything,
)

DYNAMIC_FIELDS = (
    "t",
    "hook_position",
    "hook_orientation",
    "hook_velocity",
    "hook_angular_velocity",
    "drum_angle",
    "drum_speed",
    "span_tensions",
    "span_lengths",
    "pulley_speeds",
    "kinetic_energy",
    "drum_work",
    "rope_length_error",
)


def _as_float(value) -> float:
    try:
        return float(value)
    except OverflowError:
        return math.inf


@pytest.fixture(scope="module")
def crane() -> cd.Crane:
    return cd.load_crane(REPO / "config" / "polar_crane.yaml")


def assert_finite(state: cd.CraneState) -> None:
    for name in DYNAMIC_FIELDS:
        value = np.asarray(getattr(state, name), dtype=float)
        assert np.isfinite(value).all(), f"{name} = {value}"
    assert (state.span_tensions > 0.0).all()


def assert_contract(exc: BaseException) -> None:
    """A refused call: one line, of the documented kinds; a fault keeps a finite state."""
    assert isinstance(exc, (ConfigError, CraneFault)), f"{type(exc).__name__}: {exc}"
    assert "\n" not in str(exc)
    if isinstance(exc, CraneFault) and exc.last_good_state is not None:
        assert_finite(exc.last_good_state)


@FUZZ
@given(value=st.one_of(anything, st.just(REPO / "config" / "polar_crane.yaml")))
def test_anything_but_a_crane_is_refused_by_the_simulator(value) -> None:
    with pytest.raises(ConfigError) as info:
        cd.Simulator(value)
    assert "crane" in str(info.value) and "\n" not in str(info.value)


@FUZZ
@given(position=vectors, orientation=quaternions, settled=st.booleans())
def test_any_reset_gives_a_finite_state_or_one_line(crane, position, orientation, settled) -> None:
    sim = cd.Simulator(crane, track_equilibrium=False)
    before = sim.state
    try:
        state = sim.reset(
            hook_position=position, at_equilibrium=settled, hook_orientation=orientation
        )
    except Exception as exc:  # noqa: BLE001 - the property is about which exceptions
        assert_contract(exc)
        assert sim.state is before
        return
    assert_finite(state)
    assert abs(state.rope_length_error) < 1e-9


operation = st.one_of(
    st.tuples(st.just("step"), numbers, steps),
    st.tuples(
        st.just("step_hoist"),
        st.one_of(st.floats(-31.0, -29.0), numbers),
        steps,
        st.one_of(st.none(), numbers),
    ),
    st.tuples(
        st.just("equilibrium"),
        st.one_of(st.none(), numbers),
        st.one_of(st.none(), st.floats(-35.0, -10.0), numbers),
        st.one_of(st.none(), numbers),
        st.one_of(st.just((1e-9, 1e-9)), st.lists(anything, max_size=3), anything),
    ),
    st.tuples(st.just("set_load_mass"), st.one_of(st.floats(0.0, 150_000.0), numbers)),
    st.tuples(
        st.just("set_drum_limits"), st.one_of(st.none(), numbers), st.one_of(st.none(), numbers)
    ),
)


def apply(sim: cd.Simulator, op: tuple) -> cd.CraneState | None:
    name, *args = op
    if name == "step":
        return sim.step(args[0], args[1])
    if name == "step_hoist":
        return sim.step_hoist(args[0], args[1], hoist_speed=args[2])
    if name == "equilibrium":
        return sim.equilibrium(
            drum_angle=args[0], hook_height=args[1], drum_speed=args[2], tolerances=args[3]
        )
    if name == "set_load_mass":
        sim.set_load_mass(args[0])
        return sim.state
    sim.set_drum_limits(max_speed=args[0], max_acceleration=args[1])
    return None


@FUZZ
@given(ops=st.lists(operation, min_size=1, max_size=6))
def test_any_sequence_of_calls_keeps_the_contract(crane, ops) -> None:
    """Whatever the calls and their arguments, each returns a finite state or is refused in
    one documented line, and the simulator's state stays finite and at the right time."""
    sim = cd.Simulator(crane)
    for op in ops:
        t_before = sim.state.t
        try:
            state = apply(sim, op)
        except Exception as exc:  # noqa: BLE001 - the property is about which exceptions
            assert_contract(exc)
            assert sim.state.t == t_before
            continue
        if state is not None:
            assert_finite(state)
        assert_finite(sim.state)
        if op[0] in ("step", "step_hoist"):
            assert sim.state.t > t_before and math.isfinite(sim.state.t)
            # The drive's limits hold for any command.
            assert abs(sim.state.drum_speed) <= sim.max_drum_speed * (1.0 + 1e-9)


@FUZZ
@given(flag=anything.filter(lambda value: value is not None))
def test_booleans_are_not_numbers_and_numpy_scalars_are(crane, flag) -> None:
    """``set_drum_limits(max_speed=True)`` is refused, ``np.float32(0.5)`` accepted (None
    means "unchanged")."""
    sim = cd.Simulator(crane, track_equilibrium=False)
    try:
        sim.set_drum_limits(max_speed=flag)
    except ConfigError as exc:
        assert "drum.max_speed" in str(exc)
        is_number = isinstance(flag, (int, float, np.integer, np.floating)) and not isinstance(
            flag, (bool, np.bool_)
        )
        assert not is_number or not 0.0 < _as_float(flag) < math.inf
        return
    assert not isinstance(flag, (bool, np.bool_))
    assert sim.max_drum_speed == pytest.approx(float(flag))
