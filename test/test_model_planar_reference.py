"""The package against an independent planar model of the reeving (``planar_reeving.py``).

The reference drops the y axis: every sheave and the drum are circles in the x-z plane, the
block a rigid body in it (x, z, pitch), the rope the planar common tangents and wraps, the
tension uniform (lossless). It is written from the paper's geometry and reads the crane file
with plain PyYAML; it shares no code with ``crane_dynamics``. Compared at the hook heights
``HEIGHTS``: the static equilibrium (``Simulator.equilibrium(hook_height=...)``: the hook's x
and the pitch, the tension), the x swing and pitch periods of ``cd.modes``, and for an elastic
rope (E A = 5.9e7 N) the bounce period of ``cd.modes`` and the static stiffness (a load change
at the held drum angle).

**The planar variant** (``data/planar_polar_crane.yaml``): the example crane with every
out-of-plane offset removed (all sheaves at y = 0, the drum's entries 1 mm from its middle,
a groove pitch of 1e-5 m). The reference is then the package's own problem, and the two agree
to the solvers' accuracy: the hook's x within 4e-9 m, the pitch within 1e-16 rad, the tension
within 2e-8, the periods within 2e-9, the bounce and the static stiffness within 3e-8
(relative). The same holds with the load mounted 0.1 m forward, the block pitched by 0.098
rad (the level block's pitch is 0 by symmetry). Asserted: 1e-8 m, 1e-8 rad, and 1e-6 of each
tension, period and stiffness (the issue asks for 1e-5).

**The real crane** (``config/polar_crane.yaml``) is nearly planar: neighbouring sheaves are
0.1 m apart along y, the drum's entries start 0.785 m outside pulleys 1 and 11 and move
towards them by 0.26 m per 10 m of lift. A span whose circles' planes are ``dy`` apart touches
them at the planar tangent points and is ``l' = sqrt(l^2 + dy^2)`` long, so each fall pulls the
block ``1 - l / l'`` (about ``(dy / l)^2 / 2``) less in the plane than the planar model says:
6e-5 of the weight over all falls at z = -30 m, 1.2e-3 at -2.5 m (short falls, 0.1 m apart).
The y forces also turn the block (1.2 degrees of yaw) and shift it sideways (1.6 mm at -2.5 m),
which the planar model cannot know. So on the real crane:
- the tension, the bounce period and the static stiffness differ from the planar ones by the
  correction the reference computes from the file's y coordinates (``out_of_plane``): the
  tension by ``1 / (1 - shortfall)``, the bounce by ``sqrt(1 + excess) / (1 - shortfall)``, the
  stiffness by ``(1 - shortfall)^2 / (1 + excess)`` (``excess``: the free rope's extra length).
  The measured differences match it within 0.1-0.5 % of it at -30 m, and within 2.5 % at
  -2.5 m (tension 1.195e-3 against 1.223e-3, bounce 1.554e-3 against 1.593e-3, stiffness
  -1.774e-2 against -1.782e-2 with the rope reset at that height, its drum entries 14 degrees
  out of plane); the rest is the block's y shift and yaw. Asserted within 5 % of it;
- the hook's x within twice the falls' shortfall times x (measured at most 1.2 times: 4.7e-6 m
  at -30 m, 7.9e-5 m at -2.5 m);
- the pitch within 1e-5 rad (measured 4.4e-6 rad at -2.5 m, the roll times the yaw the y
  forces cause; below 3e-7 rad at and below -10 m);
- the x swing and pitch periods within 1e-5 (measured at most 8.3e-6, at -2.5 m; 1.7e-6 at and
  below -10 m): the falls' shortfall scales the tension and the rope's curvature together,
  which their ratio to the mass mostly cancels.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import REPO
from planar_reeving import PlanarReeving

import crane_dynamics as cd

pytestmark = pytest.mark.slow  # 47 tests, about 8 s on a loaded machine

HEIGHTS = (-30.0, -20.0, -10.0, -2.5)
EA = 5.9e7  # N: the crane file's 36 mm wire rope
VARIANT = REPO / "test" / "data" / "planar_polar_crane.yaml"
REAL = REPO / "config" / "polar_crane.yaml"


def pitch(orientation: np.ndarray) -> float:
    """The block's rotation seen in the x-z plane (right-handed about +y, rad), from a unit
    quaternion (x, y, z, w): atan2 of the rotated x axis's z and x components."""
    x, y, z, w = orientation
    r02 = 2.0 * (x * z + y * w)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    return math.atan2(r02, r22)


def figures(path: Path, tmp: Path) -> dict[float, dict[str, float]]:
    """Package and planar figures at each of ``HEIGHTS`` for the crane file ``path``."""
    raw = yaml.safe_load(path.read_text())
    elastic_path = tmp / f"elastic_{path.name}"
    elastic_path.write_text(yaml.safe_dump({**raw, "rope": {"axial_stiffness": EA}}))
    crane = cd.load_crane(path)
    elastic = cd.load_crane(elastic_path)
    planar = PlanarReeving(path)
    sim = cd.Simulator(crane, track_equilibrium=False)
    out = {}
    for z in HEIGHTS:
        rest = sim.equilibrium(hook_height=z, drum_speed=0.0)
        modes = cd.modes(crane, z)
        bounce = cd.modes(elastic, z).period("z bounce")
        reference = planar.equilibrium(z)
        periods = planar.periods(z)
        spring = planar.spring(z, EA)
        falls, free = planar.out_of_plane(z)
        stiffness, planar_stiffness, spring_k, shortfall, excess = static_stiffness(raw, z, tmp)
        out[z] = {
            "x": float(rest.hook_position[0]),
            "planar x": float(reference.centroid[0]),
            "z": float(rest.hook_position[2]),
            "pitch": pitch(rest.hook_orientation),
            "planar pitch": reference.pitch,
            "tension": float(rest.span_tensions.mean()),
            "tension spread": float(np.ptp(rest.span_tensions)),
            "planar tension": reference.tension,
            "x swing": modes.period("x swing"),
            "planar x swing": periods["x swing"],
            "pitch period": modes.period("pitch"),
            "planar pitch period": periods["pitch"],
            "bounce": bounce,
            "planar bounce": spring["bounce period"],
            "spring period": spring["spring period"],
            "falls shortfall": falls,
            "free rope excess": free,
            "static k": stiffness,
            "planar static k": planar_stiffness,
            "spring k": spring_k,
            "static falls shortfall": shortfall,
            "static free rope excess": excess,
        }
    return out


def static_stiffness(raw: dict, z: float, tmp: Path) -> tuple[float, float, float, float, float]:
    """The elastic rope's static vertical stiffness at hook height ~z: the crane reset at
    rest there (``start_position`` z, so that the rope on the drum is the reset's), the load
    changed by -+100 kg at the held drum angle, 2 dW over the hook's drop. Returns it, the
    planar model's static stiffness and ``k = n^2 E A / U`` at the reset's height, and the
    planar model's out-of-plane shortfall and excess there."""
    raw = {**raw, "rope": {"axial_stiffness": EA}}
    raw["block"] = {**raw["block"], "start_position": [0.0, 0.0, z]}
    path = tmp / f"static_{z}.yaml"
    path.write_text(yaml.safe_dump(raw))
    sim = cd.Simulator(cd.load_crane(path), track_equilibrium=False)
    sim.reset(at_equilibrium=True)
    height, angle = float(sim.state.hook_position[2]), sim.state.drum_angle
    load, dm = float(raw["load"]["mass"]), 100.0
    drops = []
    for mass in (load - dm, load + dm):
        sim.set_load_mass(mass)
        drops.append(float(sim.equilibrium(drum_angle=angle, drum_speed=0.0).hook_position[2]))
    planar = PlanarReeving(raw)
    spring = planar.spring(height, EA)
    falls, free = planar.out_of_plane(height)
    weight = 2.0 * dm * float(raw["gravity"])
    return weight / (drops[0] - drops[1]), spring["static k"], spring["k"], falls, free


@pytest.fixture(scope="module", params=["level", "tilted"])
def variant(request, tmp_path_factory) -> dict[float, dict[str, float]]:
    """The planar variant's figures, as configured (level: the block hangs with its
    pitch 0 by symmetry, every sheave on one axle above the centre of mass) and with the
    load mounted 0.1 m forward (tilted: the block pitches 0.098 rad to bring the centre of
    mass under the axle, and every tangent is taken on a turned block)."""
    tmp = tmp_path_factory.mktemp(f"planar_{request.param}")
    if request.param == "level":
        return figures(VARIANT, tmp)
    raw = yaml.safe_load(VARIANT.read_text())
    raw["load"] = {**raw["load"], "mount_point": [0.1, 0.0, -0.439]}
    path = tmp / "planar_polar_crane_tilted.yaml"
    path.write_text(yaml.safe_dump(raw))
    return figures(path, tmp)


@pytest.fixture(scope="module")
def real(tmp_path_factory) -> dict[float, dict[str, float]]:
    return figures(REAL, tmp_path_factory.mktemp("real"))


# ------------------------------------------------------------- the reference on its own


@pytest.mark.parametrize("path", [VARIANT, REAL], ids=["variant", "real"])
def test_planar_gradient_is_the_derivative_of_the_rope_length(path):
    """The reference's analytic gradient (each circle's centre pulled along its spans' unit
    vectors) against central differences of its rope length, at tilted, offset poses."""
    planar = PlanarReeving(path)
    h = 1e-6
    for q in ([0.0, -30.0, 0.0], [0.3, -12.0, 0.02], [-0.2, -2.0, -0.05]):
        q = np.array(q)
        numeric = [(planar.length(q + e) - planar.length(q - e)) / (2.0 * h) for e in np.eye(3) * h]
        assert planar.gradient(q) == pytest.approx(numeric, rel=1e-7, abs=1e-7)


def test_planar_tangent_points_lie_on_the_reevings_sides():
    """At the plumb pose the reference's tangent points are on the x sides that
    ../shared/paper/example_crane.md gives for each span (drum-left to drum-right), the
    drum falls plumb at x = +0.40 and the crossing 5-6 from 5's -x to 6's +x side."""
    planar = PlanarReeving(REAL)
    q = planar.pose_at(-30.0, 0.0, 0.0)
    centres = planar.centres(q)
    _, dirs, nus = planar.spans(q)
    # (side on the leaving circle, side on the arriving circle) of each span, as +1 / -1 in x.
    sides = [(+1, +1), (-1, -1), (+1, +1), (-1, -1), (+1, +1), (-1, +1)]
    sides += [(-1, -1), (+1, +1), (-1, -1), (+1, +1), (-1, -1), (+1, +1)]
    circles = planar.circles
    for k, (leave, arrive) in enumerate(sides):
        a, b = circles[k], circles[k + 1]
        pa = centres[k] + a.radius * a.sense * nus[k]
        pb = centres[k + 1] + b.radius * b.sense * nus[k]
        assert np.sign(pa[0] - centres[k][0]) == leave, (k, a.name)
        assert np.sign(pb[0] - centres[k + 1][0]) == arrive, (k, b.name)
        assert np.dot(pb - pa, dirs[k]) > 0.0
    assert planar.spans(q)[1][0] == pytest.approx([0.0, -1.0], abs=1e-12)  # plumb from the drum
    first = centres[0] + circles[0].radius * circles[0].sense * nus[0]
    assert first[0] == pytest.approx(0.40, abs=1e-12)


# ------------------------------------------------------------ the strictly planar variant


@pytest.mark.parametrize("z", HEIGHTS)
def test_variant_statics_match_the_planar_model(variant, z):
    """The planar variant's equilibrium at hook height z: the hook's x within 1e-8 m (the
    hook sits 67-72 mm forward of the fixed sheaves level, 13-18 mm tilted), the pitch within
    1e-8 rad, the tension within 1e-6."""
    f = variant[z]
    assert f["z"] == pytest.approx(z, abs=1e-9)
    assert abs(f["x"] - f["planar x"]) < 1e-8
    assert abs(f["pitch"] - f["planar pitch"]) < 1e-8
    assert f["tension spread"] < 1e-9 * f["tension"]
    assert f["tension"] == pytest.approx(f["planar tension"], rel=1e-6)


@pytest.mark.parametrize("z", HEIGHTS)
def test_variant_swing_and_pitch_periods_match_the_planar_model(variant, z):
    """cd.modes' x swing and pitch periods on the planar variant within 1e-6 of the planar
    model's T H on (x, pitch) with the mass matrix diag(m, J)."""
    f = variant[z]
    assert f["x swing"] == pytest.approx(f["planar x swing"], rel=1e-6)
    assert f["pitch period"] == pytest.approx(f["planar pitch period"], rel=1e-6)


@pytest.mark.parametrize("z", HEIGHTS)
def test_variant_bounce_is_the_reevings_spring(variant, z):
    """The elastic rope's bounce (cd.modes, E A 5.9e7 N) on the planar variant within 1e-6
    of the planar model's bounce (its three modes with the rope's stiffness
    grad F grad F^T E A / U added), and against 2 pi sqrt(m / k), k = n^2 E A / U, within the
    shift the rope tension's own stiffness T H gives the planar bounce (1.3e-5 at -2.5 m,
    below 4e-7 at and below -10 m) plus 1e-6."""
    f = variant[z]
    assert f["bounce"] == pytest.approx(f["planar bounce"], rel=1e-6)
    shift = abs(f["planar bounce"] / f["spring period"] - 1.0)
    assert abs(f["bounce"] / f["spring period"] - 1.0) < shift + 1e-6


@pytest.mark.parametrize("z", HEIGHTS)
def test_variant_static_stiffness_is_the_reevings_spring(variant, z):
    """The elastic rope's static stiffness on the planar variant (a load change at the held
    drum angle over the hook's drop) within 1e-6 of the planar model's (the full stiffness
    with x and the pitch free to settle), and against k = n^2 E A / U within the planar
    model's own difference between the two (2.6e-5 at -2.5 m, below 7e-7 at and below
    -10 m: the tension's stiffness T H couples the drop to x and the pitch) plus 1e-6."""
    f = variant[z]
    assert f["static k"] == pytest.approx(f["planar static k"], rel=1e-6)
    shift = abs(f["planar static k"] / f["spring k"] - 1.0)
    assert abs(f["static k"] / f["spring k"] - 1.0) < shift + 1e-6


# ---------------------------------------------------------------------- the real crane


@pytest.mark.parametrize("z", HEIGHTS)
def test_real_crane_tension_bounce_and_stiffness_differ_by_the_fleet_correction(real, z):
    """On the real crane the tension, the bounce period and the static stiffness differ from
    the planar ones by the out-of-plane correction the planar model computes from the file's
    y coordinates (module docstring), within 5 % of it."""
    f = real[z]
    falls, free = f["falls shortfall"], f["free rope excess"]
    tension = f["tension"] / f["planar tension"] - 1.0
    bounce = f["bounce"] / f["planar bounce"] - 1.0
    assert tension == pytest.approx(1.0 / (1.0 - falls) - 1.0, rel=0.05)
    assert bounce == pytest.approx(math.sqrt(1.0 + free) / (1.0 - falls) - 1.0, rel=0.05)
    falls, free = f["static falls shortfall"], f["static free rope excess"]
    stiffness = f["static k"] / f["planar static k"] - 1.0
    assert stiffness == pytest.approx((1.0 - falls) ** 2 / (1.0 + free) - 1.0, rel=0.05)


@pytest.mark.parametrize("z", HEIGHTS)
def test_real_crane_statics_are_the_planar_ones_to_the_fleet_angles(real, z):
    """The real crane's hook x within twice the falls' shortfall times x of the planar one,
    the pitch within 1e-5 rad (module docstring)."""
    f = real[z]
    assert abs(f["x"] - f["planar x"]) < 2.0 * f["falls shortfall"] * abs(f["planar x"])
    assert abs(f["pitch"] - f["planar pitch"]) < 1e-5


@pytest.mark.parametrize("z", HEIGHTS)
def test_real_crane_swing_and_pitch_periods_match_the_planar_model(real, z):
    """The real crane's x swing and pitch periods within 1e-5 of the planar model's."""
    f = real[z]
    assert f["x swing"] == pytest.approx(f["planar x swing"], rel=1e-5)
    assert f["pitch period"] == pytest.approx(f["planar pitch period"], rel=1e-5)
