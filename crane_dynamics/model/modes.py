"""Small oscillations of the hook block about its equilibrium: periods and mode shapes.

The block is a rigid body with coordinates ``delta = (com offset (3), rotation vector (3))``
about the equilibrium pose, held by the inextensible rope ``L(q) = 0`` with the drum held.
Lagrange's equations, linearised (the weight acts at the centre of mass, so it adds no
stiffness in these coordinates; the rope's tension T does, through the curvature of the
length it conserves)::

    M delta'' = -T H delta - dT grad L,     grad L . delta = 0

with ``M = diag(m, m, m, J_world)`` and ``H`` the Hessian of ``L`` in ``delta``. ``H`` is the
central difference of the exact gradient (the same rows the dynamic step uses), symmetrised:
the exponential-map coordinates add only an antisymmetric part to it at first order. On the
null space ``N`` of ``grad L`` the modes solve ``N^T T H N v = omega^2 N^T M N v``: five
oscillations (two swings, yaw, pitch, roll). The sixth direction, the bounce, is what the
inextensible rope forbids; it is reported with period 0. With an elastic rope (``rope:
axial_stiffness`` E A) the tension also changes with the stretch, ``dT = grad L . delta / C``
(``C`` the stretch per newton, the spans' lengths over E A), which adds the stiffness
``grad L grad L^T / C``: six oscillations, the bounce among them.

Friction is not in this linearisation: with the drum held the tension steps act as a damper
(the rope speeds over the sheaves are proportional to the velocities), which the periods here
do not include; simulate with lossless sheaves to compare (docs/model.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.linalg import eigh, null_space

from crane_dynamics.model.body import matrix, rotate
from crane_dynamics.model.config import Crane
from crane_dynamics.model.layout import REF_BETA, rope_views
from crane_dynamics.model.tension import segment_lengths

if TYPE_CHECKING:
    from crane_dynamics.model.simulator import Simulator

# Central-difference step of the gradient (m and rad): truncation ~ h^2 x third derivative
# (~1e-12 relative), rounding ~ 1e-16 x |grad| / h (~1e-9 relative).
HESSIAN_STEP = 1e-5
LABELS = ("x swing", "y swing", "z bounce", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class Modes:
    """Small-oscillation modes at one hook height, in ascending frequency, the bounce last.

    Attributes:
        hook_height: the centroid's height (m) at the equilibrium.
        periods: (6,) s; the bounce, forbidden by the inextensible rope, has period 0.
        frequencies: (6,) rad/s (inf for the bounce).
        shapes: (6, 6) one mode per row: centre-of-mass displacement (m) and rotation vector
            (rad), world axes, scaled to unit modal mass (kg m^2 for the rotations).
        labels: the dominant motion of each mode (by its share of the kinetic energy).
        tension: the span tension at the equilibrium (N), uniform with the drum held.
    """

    hook_height: float
    periods: np.ndarray
    frequencies: np.ndarray
    shapes: np.ndarray
    labels: tuple[str, ...]
    tension: float

    def period(self, label: str) -> float:
        """The period (s) of the mode whose dominant motion is ``label`` (e.g. "x swing")."""
        return float(self.periods[self.labels.index(label)])

    def lines(self) -> list[str]:
        """A printable table of the modes."""
        rows = [f"hook height {self.hook_height:.3f} m, span tension {self.tension:.0f} N"]
        for label, period, frequency in zip(self.labels, self.periods, self.frequencies):
            if np.isfinite(frequency):
                rows.append(
                    f"  {label:<10} period {period:9.4f} s   "
                    f"frequency {frequency / (2 * np.pi):8.4f} Hz"
                )
            else:
                rows.append(f"  {label:<10} rigid (the inextensible rope forbids it)")
        return rows


def modes(crane: Crane, hook_height: float) -> Modes:
    """The block's small-oscillation modes about its equilibrium at ``hook_height`` (m), with
    the drum held and the tension of a resting rope (friction steps zero). The rope is the
    crane's as reeved at its configured start (``block.start_position``), wound or unwound to
    that height; :meth:`Simulator.modes` gives them for a simulator's own rope."""
    from crane_dynamics.model.simulator import Simulator

    return simulator_modes(Simulator(crane, track_equilibrium=False), hook_height)


def simulator_modes(sim: Simulator, hook_height: float | None = None) -> Modes:
    """The modes of ``sim``'s rope (its reference is where it was last reset) about the
    equilibrium at ``hook_height``, or at the current drum angle if None."""
    if hook_height is None:
        rest = sim.equilibrium(drum_speed=0.0)
    else:
        rest = sim.equilibrium(hook_height=hook_height, drum_speed=0.0)
    compiled = sim.compiled
    body = compiled.body
    rotation = matrix(rest.hook_orientation)
    com = rest.hook_position + rotation @ body.centre_of_mass
    centroid = rest.hook_position
    carrier = (rest.bridge_angle, rest.trolley_position)
    beta = compiled.closed_form(
        rotation, centroid, carrier, compiled.views(sim.model_buffer).end_val[REF_BETA]
    )
    tension = float(rest.span_tensions[0])

    def gradient(delta: np.ndarray) -> np.ndarray:
        orientation = rotate(rest.hook_orientation, delta[3:])
        turned = matrix(orientation)
        centre = com + delta[:3]
        rope = compiled.evaluate(
            turned,
            centre - turned @ body.centre_of_mass,
            rest.drum_angle,
            beta,
            centre,
            model=sim.model_buffer,
            carrier=carrier,
        )
        return rope.jacobian[:6].copy()

    base = gradient(np.zeros(6))
    hessian = np.empty((6, 6))
    for j in range(6):
        step = np.zeros(6)
        step[j] = HESSIAN_STEP
        hessian[:, j] = (gradient(step) - gradient(-step)) / (2.0 * HESSIAN_STEP)
    hessian = 0.5 * (hessian + hessian.T)
    mass = np.zeros((6, 6))
    mass[:3, :3] = body.mass * np.eye(3)
    mass[3:, 3:] = rotation @ body.inertia @ rotation.T
    compliance = 1.0 / sim.crane.rope.axial_stiffness
    if compliance > 0.0:
        # An elastic rope: the tension changes by grad L . delta / C (C the stretch per newton,
        # the spans in series along the rope), a stiffness grad L grad L^T / C on top of the
        # tension's; all six are oscillations, the bounce among them.
        # Each segment (tension.segment_lengths: a span and its parts of the wraps, at its own
        # tension) holds u = l / (1 + T / (E A)) of unstretched rope and stretches by u / (E A)
        # per newton.
        here = compiled.evaluate(
            rotation, centroid, rest.drum_angle, beta, com, model=sim.model_buffer, carrier=carrier
        )
        segments = np.empty(rest.span_tensions.shape[0])
        segment_lengths(
            compiled.views(sim.model_buffer),
            rope_views(here.buffer, compiled.spans, compiled.drum_ends),
            segments,
        )
        material = segments / (1.0 + compliance * rest.span_tensions)
        stretch = compliance * float(material @ (rest.span_tensions / tension))
        stiffness = tension * hessian + np.outer(base, base) / stretch
        squared, vectors = eigh(stiffness, mass)
        frequencies = np.sqrt(np.clip(squared, 0.0, None))
        with np.errstate(divide="ignore"):
            periods = 2.0 * np.pi / frequencies
        shapes = vectors.T
        return Modes(
            hook_height=float(rest.hook_position[2]),
            periods=periods,
            frequencies=frequencies,
            shapes=shapes,
            labels=tuple(_label(shape, mass) for shape in shapes),
            tension=tension,
        )
    basis = null_space(base[None, :])  # (6, 5)
    stiffness = tension * basis.T @ hessian @ basis
    squared, vectors = eigh(stiffness, basis.T @ mass @ basis)
    shapes = (basis @ vectors).T  # unit modal mass
    frequencies = np.sqrt(np.clip(squared, 0.0, None))
    bounce = base / np.sqrt(base @ np.linalg.solve(mass, base)) @ np.linalg.inv(mass)
    shapes = np.vstack((shapes, bounce))
    frequencies = np.append(frequencies, np.inf)
    with np.errstate(divide="ignore"):
        periods = np.where(np.isfinite(frequencies), 2.0 * np.pi / frequencies, 0.0)
    labels = tuple(_label(shape, mass) for shape in shapes[:5]) + ("z bounce",)
    return Modes(
        hook_height=float(rest.hook_position[2]),
        periods=periods,
        frequencies=frequencies,
        shapes=shapes,
        labels=labels,
        tension=tension,
    )


def _label(shape: np.ndarray, mass: np.ndarray) -> str:
    """The coordinate that carries most of the mode's kinetic energy."""
    energy = shape * (mass @ shape)
    return LABELS[int(np.argmax(energy))]
