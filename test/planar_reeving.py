"""An independent planar (x-z) model of a reeving whose pulley shafts are all parallel to y.

A reference for the tests, written from the paper's geometry
(../shared/paper/hook_block_dynamics_polar_crane.md, Sections 3 and 5) and the crane file's
numbers read with plain PyYAML. It shares no code with ``crane_dynamics``: nothing here imports
it, and nothing is taken from its compiled crane.

The model drops every y coordinate. Each pulley is a circle in the x-z plane (its centre's x
and z, half its diameter), the drum a circle of its pitch radius. The hook block is a rigid
body in the plane with coordinates ``q = (X, Z, theta)``: its centre of mass (block and load)
and its pitch, right-handed about +y. A block point ``p`` (block frame, x-z) is at
``(X, Z) + R(theta) (p - c)``, ``c`` the centre of mass in the block frame.

**A span** runs from circle A to circle B. Walking the reeving, the rope runs round a circle
in the sense ``s`` (+1: counter-clockwise about +y, i.e. clockwise in a drawing with x to the
right and z up). The rope's direction at a contact point with radius vector ``m`` is
``s t(m)``, ``t(m) = (m_z, -m_x)`` (the motion of ``m`` turned about +y). A straight span of
direction ``d`` therefore touches A at ``m_A = s_A nu`` and B at ``m_B = s_B nu``, with
``nu = (-d_z, d_x)``; the tangency ``(b - a) . nu = r_A s_A - r_B s_B = rho`` fixes ``d`` in
closed form: ``d`` at the angle ``alpha - asin(rho / |b - a|)`` (``alpha`` the angle of
``b - a``), the span ``sqrt(|b - a|^2 - rho^2)`` long. Equal senses give the external tangent,
opposite senses the crossing one.

**The rope length** ``F(q) = spans + sum r_i wrap_i + drum terms`` is the free rope with the
drum held. A wrap is the angle from the arriving to the leaving contact point, advanced in the
pulley's sense. On the drum the rope's tangent point slides: the start end (the reeving's
``from``) leaves the drum in the sense that unwinds it, the finish end arrives in the sense that
winds it (a positive drum angle, right-handed about ``drum.axis``, winds rope on), and the
wound length changes by the helix radius ``sqrt(r^2 + (p / 2 pi)^2)`` times the tangent point's
advance (Eq. 32, 37 for a held drum).

**Statics** (lossless: one tension T along the rope). The potential is ``m g Z``; with the drum
held the rope keeps ``F`` constant, so equilibrium is ``m g e_Z + T grad F = 0``:
``dF/dX = dF/dtheta = 0`` and ``T = m g / n``, ``n = -dF/dZ`` (the number of falls the block
hangs on, ~12). At a given hook height (the block centroid's z) the two conditions are solved
for X and theta (scipy's ``fsolve``, then Newton to a step below 1e-13).

**Small oscillations** about it. With the centre of mass as coordinate the weight's potential
is linear, so gravity adds no stiffness; the rope's does: ``T H``, ``H`` the Hessian of ``F``.
The inextensible rope keeps ``grad F . dq = 0``, which at equilibrium (``grad F = -n e_Z``) is
``dZ = 0``: the modes solve ``T H_(X,theta) v = omega^2 diag(m, J) v`` on (X, theta), the x
swing and the pitch. An elastic rope of axial stiffness E A holds ``U = F_free / (1 + T / E A)``
of unstretched rope (``F_free``: spans and pulley wraps, the rope between the drum's tangent
points); it adds ``grad F grad F^T E A / U`` on all three coordinates, and its vertical
spring is ``k = n^2 E A / U``; with x and the pitch free to settle under a weight added at
the load's mount, the static stiffness is that of the full matrix (``K^-1``).

**Out of the plane** (``out_of_plane``): from the crane file's y coordinates, the spans'
lengths ``sqrt(l^2 + dy^2)`` at the planar tangent points, the size of what the planar model
drops on a crane that is nearly planar.

The gradient of ``F`` is analytic (the circles' centres move along the unit vectors of their
spans: ``dF/db = d_in - d_out``); the Hessian is its central difference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from scipy.linalg import eigh
from scipy.optimize import fsolve

# Central-difference step of the analytic gradient (m, rad): truncation ~1e-12 relative,
# rounding ~1e-16 * |grad| / h ~ 1e-9 relative.
HESSIAN_STEP = 1e-6


@dataclass(frozen=True)
class Circle:
    """A circle of the rope path in the x-z plane. ``centre`` is world (x, z) on the trolley
    and the drum, block-frame (x, z) on the block; ``sense`` +1 is counter-clockwise about +y."""

    name: str
    centre: tuple[float, float]
    radius: float
    sense: int
    on_block: bool
    kind: str  # "pulley", "drum_start", "drum_finish"


@dataclass(frozen=True)
class Equilibrium:
    """A planar static equilibrium. ``q`` = (X, Z, theta) of the centre of mass; ``centroid``
    the block centroid's (x, z) (the hook position); ``tension`` the uniform rope tension;
    ``falls`` n = -dF/dZ."""

    q: np.ndarray
    centroid: np.ndarray
    pitch: float
    tension: float
    falls: float


class PlanarReeving:
    """The planar model of the crane described by a crane file (a path or its parsed mapping)."""

    def __init__(self, source: Path | str | dict) -> None:
        if isinstance(source, dict):
            raw = source
        else:
            raw = yaml.safe_load(Path(source).read_text())
        self.gravity = float(raw["gravity"])
        block, load = raw["block"], raw["load"]
        self.block_mass = float(block["mass"])
        self.load_mass = float(load["mass"])
        self.mass = self.block_mass + self.load_mass
        mount = np.array([float(load["mount_point"][0]), float(load["mount_point"][2])])
        self.mount = mount
        self.com = self.load_mass * mount / self.mass  # block frame (x, z)
        # Pitch inertia about the centre of mass: the block's Jyy moved there, plus the point
        # load at its mount.
        self.pitch_inertia = (
            float(block["inertia"][1])
            + self.block_mass * float(self.com @ self.com)
            + self.load_mass * float((mount - self.com) @ (mount - self.com))
        )
        pulleys = {int(p["id"]): p for p in raw["pulleys"]}
        drum = raw["drum"]
        self.drum_radius = float(drum["pitch_radius"])
        pitch = float(drum["groove_pitch"])
        self.helix_radius = math.hypot(self.drum_radius, pitch / (2.0 * math.pi))
        axis_y = float(drum["axis"][1])
        if abs(abs(axis_y) - 1.0) > 1e-12:
            raise ValueError("the planar model needs the drum axis along y")
        drum_centre = (float(drum["centre"][0]), float(drum["centre"][2]))
        # A positive drum angle turns the surface as sign(axis_y) about +y and winds rope on:
        # the start end's rope leaves against that motion, the finish end's arrives with it.
        winding = 1 if axis_y > 0 else -1
        circles = [
            Circle("drum_start", drum_centre, self.drum_radius, -winding, False, "drum_start")
        ]
        # The y coordinates the planar model drops (for ``out_of_plane``): the rope entries on
        # the drum at the start, how they travel as the drum winds, the pulleys' centres.
        ends = {str(e["id"]): e for e in drum["ends"]}
        start_end, finish_end = ends[str(raw["reeving"]["from"])], ends[str(raw["reeving"]["to"])]
        self._groove_pitch = pitch
        self._drum_y = float(drum["centre"][1])
        self._entries = [
            (
                float(e["entry"][1]),
                1.0 if e.get("travel", "toward_centre") == "toward_centre" else -1.0,
            )
            for e in (start_end, finish_end)
        ]
        ys = [float(start_end["entry"][1])]
        for via in raw["reeving"]["via"]:
            p = pulleys[int(via["pulley"])]
            shaft = [float(v) for v in p["shaft"]]
            if abs(shaft[0]) > 0 or abs(shaft[2]) > 0:
                raise ValueError(f"pulley {p['id']}: the planar model needs shafts along y")
            sense = (1 if via["wrap"] == "ccw" else -1) * (1 if shaft[1] > 0 else -1)
            ys.append(float(p["centre"][1]))
            circles.append(
                Circle(
                    f"pulley {p['id']}",
                    (float(p["centre"][0]), float(p["centre"][2])),
                    0.5 * float(p["diameter"]),
                    sense,
                    p["body"] == "block",
                    "pulley",
                )
            )
        circles.append(
            Circle("drum_finish", drum_centre, self.drum_radius, winding, False, "drum_finish")
        )
        self.circles = tuple(circles)
        self._pulley_ys = np.array(ys[1:])
        start = [float(v) for v in block["start_position"]]
        self.start = self.pose_at(start[2], start[0], 0.0)

    # ----------------------------------------------------------------- geometry
    def centres(self, q: np.ndarray) -> np.ndarray:
        """World (x, z) of every circle's centre at the pose q, (n, 2)."""
        c, s = math.cos(q[2]), math.sin(q[2])
        # Right-handed about +y: x' = c x + s z, z' = -s x + c z.
        rot = np.array([[c, s], [-s, c]])
        out = np.empty((len(self.circles), 2))
        for i, circle in enumerate(self.circles):
            p = np.array(circle.centre)
            out[i] = q[:2] + rot @ (p - self.com) if circle.on_block else p
        return out

    def spans(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each span's length (k,), unit direction (k, 2) and the normal nu (k, 2)."""
        centres = self.centres(q)
        k = len(self.circles) - 1
        lengths, dirs, nus = np.empty(k), np.empty((k, 2)), np.empty((k, 2))
        for j in range(k):
            a, b = self.circles[j], self.circles[j + 1]
            delta = centres[j + 1] - centres[j]
            dist = math.hypot(delta[0], delta[1])
            rho = a.radius * a.sense - b.radius * b.sense
            psi = math.atan2(delta[1], delta[0]) - math.asin(rho / dist)
            d = np.array([math.cos(psi), math.sin(psi)])
            lengths[j] = math.sqrt(dist * dist - rho * rho)
            dirs[j] = d
            nus[j] = (-d[1], d[0])
        return lengths, dirs, nus

    def parts(self, q: np.ndarray) -> tuple[float, float, float]:
        """The rope length's parts at q: (spans, pulley wraps r * angle, drum terms)."""
        lengths, _, nus = self.spans(q)
        wraps = 0.0
        drum = 0.0
        for i, circle in enumerate(self.circles):
            if circle.kind == "pulley":
                arrive = circle.sense * nus[i - 1]
                leave = circle.sense * nus[i]
                # Advance in sense s about +y = decreasing atan2(z, x).
                angle = circle.sense * (
                    math.atan2(arrive[1], arrive[0]) - math.atan2(leave[1], leave[0])
                )
                wraps += circle.radius * (angle % (2.0 * math.pi))
            elif circle.kind == "drum_start":
                m = circle.sense * nus[0]
                # The wound rope grows as the leaving point advances along the rope.
                drum += self.helix_radius * (-circle.sense * math.atan2(m[1], m[0]))
            else:
                m = circle.sense * nus[-1]
                # ... and shrinks as the arriving point advances towards the anchor.
                drum -= self.helix_radius * (-circle.sense * math.atan2(m[1], m[0]))
        return float(lengths.sum()), wraps, drum

    def length(self, q: np.ndarray) -> float:
        """F(q): spans + pulley wraps + drum terms (a constant apart) with the drum held."""
        return float(sum(self.parts(q)))

    def free_rope(self, q: np.ndarray) -> float:
        """Spans and pulley wraps: the rope between the drum's two tangent points (m)."""
        spans, wraps, _ = self.parts(q)
        return spans + wraps

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """dF/dq (3,), analytic: each block circle's centre moves along d_in - d_out."""
        _, dirs, _ = self.spans(q)
        c, s = math.cos(q[2]), math.sin(q[2])
        drot = np.array([[-s, c], [-c, -s]])
        grad = np.zeros(3)
        for i, circle in enumerate(self.circles):
            if not circle.on_block:
                continue
            pull = dirs[i - 1] - dirs[i]
            grad[:2] += pull
            grad[2] += pull @ (drot @ (np.array(circle.centre) - self.com))
        # The drum's helix radius differs from its radius: the tangent point's slide adds
        # (r_h - r) * its advance, whose gradient is that of the span's direction angle.
        if self.helix_radius != self.drum_radius:
            grad += (self.helix_radius - self.drum_radius) * self._drum_slide_gradient(q)
        return grad

    def _drum_slide_gradient(self, q: np.ndarray, h: float = 1e-7) -> np.ndarray:
        def slide(qq: np.ndarray) -> float:
            _, _, drum = self.parts(qq)
            return drum / self.helix_radius

        out = np.empty(3)
        for j in range(3):
            e = np.zeros(3)
            e[j] = h
            out[j] = (slide(q + e) - slide(q - e)) / (2.0 * h)
        return out

    def hessian(self, q: np.ndarray) -> np.ndarray:
        """d2F/dq2 (3, 3): central differences of the analytic gradient, symmetrised."""
        out = np.empty((3, 3))
        for j in range(3):
            e = np.zeros(3)
            e[j] = HESSIAN_STEP
            out[:, j] = (self.gradient(q + e) - self.gradient(q - e)) / (2.0 * HESSIAN_STEP)
        return 0.5 * (out + out.T)

    # ------------------------------------------------------------------ statics
    def pose_at(self, hook_height: float, x: float, pitch: float) -> np.ndarray:
        """q for a block centroid at height ``hook_height`` with centre of mass at x, pitch."""
        c, s = math.cos(pitch), math.sin(pitch)
        com_z = -s * self.com[0] + c * self.com[1]
        return np.array([x, hook_height + com_z, pitch])

    def centroid(self, q: np.ndarray) -> np.ndarray:
        """The block centroid's world (x, z) at q."""
        c, s = math.cos(q[2]), math.sin(q[2])
        rot = np.array([[c, s], [-s, c]])
        return q[:2] - rot @ self.com

    def equilibrium(self, hook_height: float) -> Equilibrium:
        """The static equilibrium with the block centroid at ``hook_height`` (m)."""

        def residual(u: np.ndarray) -> np.ndarray:
            g = self.gradient(self.pose_at(hook_height, u[0], u[1]))
            return np.array([g[0], g[2]])

        # fsolve to start, then Newton on the analytic residual (central-difference Jacobian)
        # to a step below 1e-13 m and rad.
        solution = np.asarray(fsolve(residual, [0.0, 0.0]), dtype=float)
        for _ in range(20):
            jac = np.empty((2, 2))
            for j in range(2):
                e = np.zeros(2)
                e[j] = HESSIAN_STEP
                jac[:, j] = (residual(solution + e) - residual(solution - e)) / (2.0 * HESSIAN_STEP)
            step = np.linalg.solve(jac, -residual(solution))
            solution = solution + step
            if np.abs(step).max() < 1e-13:
                break
        else:
            raise RuntimeError(f"planar equilibrium at z = {hook_height} did not converge")
        q = self.pose_at(hook_height, solution[0], solution[1])
        falls = -float(self.gradient(q)[1])
        return Equilibrium(
            q=q,
            centroid=self.centroid(q),
            pitch=float(q[2]),
            tension=self.mass * self.gravity / falls,
            falls=falls,
        )

    # ------------------------------------------------------------------- modes
    def periods(self, hook_height: float) -> dict[str, float]:
        """The x swing and pitch periods (s) of the inextensible rope, drum held."""
        rest = self.equilibrium(hook_height)
        stiffness = rest.tension * self.hessian(rest.q)[np.ix_([0, 2], [0, 2])]
        mass = np.diag([self.mass, self.pitch_inertia])
        squared, shapes = eigh(stiffness, mass)
        labels = [
            "x swing" if abs(v[0]) * self.mass > abs(v[1]) * self.pitch_inertia else "pitch"
            for v in shapes.T
        ]
        periods = 2.0 * math.pi / np.sqrt(squared)
        return dict(zip(labels, periods))

    def spring(self, hook_height: float, axial_stiffness: float) -> dict[str, float]:
        """The elastic rope at the equilibrium at ``hook_height``, drum held: ``k`` = n^2 E A / U
        (N/m), the vertical spring alone; its period 2 pi sqrt(m / k); the bounce period of
        the three coupled planar modes; and the static stiffness: a weight added at the load's
        mount over the hook centroid's drop, with x and the pitch free to settle
        (``K^-1``, K the full stiffness)."""
        rest = self.equilibrium(hook_height)
        unstretched = self.free_rope(rest.q) / (1.0 + rest.tension / axial_stiffness)
        k = rest.falls**2 * axial_stiffness / unstretched
        grad = self.gradient(rest.q)
        stiffness = rest.tension * self.hessian(rest.q) + np.outer(grad, grad) * (
            axial_stiffness / unstretched
        )
        mass = np.diag([self.mass, self.mass, self.pitch_inertia])
        squared, shapes = eigh(stiffness, mass)
        # The bounce: the mode whose kinetic energy is mostly the vertical motion.
        bounce = int(np.argmax(shapes[1] ** 2 * self.mass))
        # A unit weight at the mount: force -e_Z and its moment about the centre of mass
        # (right-handed about +y: r_z F_x - r_x F_z = r_x).
        c, s = math.cos(rest.q[2]), math.sin(rest.q[2])
        rot = np.array([[c, s], [-s, c]])
        arm = rot @ (self.mount - self.com)
        move = np.linalg.solve(stiffness, np.array([0.0, -1.0, arm[0]]))
        # The centroid is at q - R(theta) c: its height moves by dZ - d(R c)_z / dtheta dtheta.
        drop = -(move[1] - (-c * self.com[0] - s * self.com[1]) * move[2])
        return {
            "static k": 1.0 / drop,
            "k": k,
            "spring period": 2.0 * math.pi * math.sqrt(self.mass / k),
            "bounce period": 2.0 * math.pi / math.sqrt(squared[bounce]),
            "unstretched": unstretched,
        }

    # ------------------------------------------------------------ out of plane
    def out_of_plane(self, hook_height: float) -> tuple[float, float]:
        """What the planar model drops, at the equilibrium at ``hook_height``, from the crane
        file's y coordinates (the block at y = 0).

        A span between circles whose planes are ``dy`` apart touches them at the planar
        tangent points (the tangency conditions involve only in-plane radii) and is
        ``l' = sqrt(l^2 + dy^2)`` long; its pull in the plane is short by ``1 - l / l'``
        (about ``(dy / l)^2 / 2``). The drum's entries move along the axis by the groove pitch
        per turn from their start (the drum turned by the rope wound since the start pose).
        Returns ``(falls, free_rope)``: the relative shortfall of the falls' vertical pull
        ``sum (1 - l / l') |dl/dZ| / n``, and the relative excess of the free rope
        ``sum (l' - l) / F_free``."""
        rest = self.equilibrium(hook_height)
        turned = (self.length(self.start) - self.length(rest.q)) / (2.0 * self.helix_radius)
        shift = self._groove_pitch * turned / (2.0 * math.pi)
        entries = [
            y - math.copysign(travel * shift, y - self._drum_y) for y, travel in self._entries
        ]
        ys = np.concatenate(([entries[0]], self._pulley_ys, [entries[1]]))
        dy = np.diff(ys)
        lengths, _, _ = self.spans(rest.q)
        centres = self.centres(rest.q)
        # The span length's own rate in Z (the wraps take the tangent points' slide).
        rate = np.abs(np.diff(centres[:, 1])) / lengths
        spatial = np.hypot(lengths, dy)
        falls = float(np.sum((1.0 - lengths / spatial) * rate)) / rest.falls
        free = float(np.sum(spatial - lengths)) / self.free_rope(rest.q)
        return falls, free
