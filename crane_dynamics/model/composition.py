"""One outer step as a sequence of RATTLE steps, compiled (:mod:`crane_dynamics.model.integrator`
sizes it and words its results).

:func:`sized_step` takes the stages (fractions of the outer ``dt``, a negative one running
backward in time) one :func:`~crane_dynamics.model.dynamics.drive_step` each, with the drive's
speeds interpolated along the outer step, then the companion's (fewer, from the same start),
and the two results' differences in the hook position and the orientation. One compiled call: from Python each kernel call costs some microseconds of
dispatch and argument handling, a tenth of a step.
"""

from __future__ import annotations

import math

import numba

from crane_dynamics.model.dynamics import (
    CMD_BRAKE,
    CMD_HEIGHT,
    CMD_HOIST_SPEED,
    CMD_TRACK,
    STEP_OK,
    drive_step,
    follow,
)
from crane_dynamics.model.jit_cache import KERNEL_OPTIONS
from crane_dynamics.model.layout import (
    BRAKE,
    BRAKE_DECELERATION,
    BRIDGE_SPEED,
    COM,
    COM_OFFSET,
    DRUM_SPEED_NOW,
    FIXED_SIZE,
    MAX_BRIDGE_ACCELERATION,
    MAX_BRIDGE_SPEED,
    MAX_DRUM_ACCELERATION,
    MAX_DRUM_SPEED,
    MAX_TROLLEY_ACCELERATION,
    MAX_TROLLEY_SPEED,
    ORIENTATION,
    RATIOS,
    TENSION,
    TROLLEY_SPEED,
    VELOCITY,
    XI_NOW,
    T,
)


@numba.njit(**KERNEL_OPTIONS)
def _rotated(record, fm, i):
    """Component ``i`` of R c: the centre of mass's offset from the centroid, in the world."""
    x = record[ORIENTATION]
    y = record[ORIENTATION + 1]
    z = record[ORIENTATION + 2]
    w = record[ORIENTATION + 3]
    c0 = fm[COM_OFFSET]
    c1 = fm[COM_OFFSET + 1]
    c2 = fm[COM_OFFSET + 2]
    if i == 0:
        return (
            (1.0 - 2.0 * (y * y + z * z)) * c0
            + 2.0 * (x * y - z * w) * c1
            + 2.0 * (x * z + y * w) * c2
        )
    if i == 1:
        return (
            2.0 * (x * y + z * w) * c0
            + (1.0 - 2.0 * (x * x + z * z)) * c1
            + 2.0 * (y * z - x * w) * c2
        )
    return (
        2.0 * (x * z - y * w) * c0 + 2.0 * (y * z + x * w) * c1 + (1.0 - 2.0 * (x * x + y * y)) * c2
    )


@numba.njit(**KERNEL_OPTIONS)
def centroid_height(record, fm):
    """The block centroid's z (m) in a record."""
    return record[COM + 2] - _rotated(record, fm, 2)


@numba.njit(**KERNEL_OPTIONS)
def centroid_z_rate(record, fm):
    """The block centroid's vertical speed (m/s): the centre of mass's less omega x (R c)."""
    rx = _rotated(record, fm, 0)
    ry = _rotated(record, fm, 1)
    return record[VELOCITY + 2] - (record[XI_NOW + 3] * ry - record[XI_NOW + 4] * rx)


@numba.njit(**KERNEL_OPTIONS)
def differences(a, b, fm):
    """The hook centroid's distance (m) and the orientations' angle (rad) between records."""
    squared = 0.0
    for i in range(3):
        delta = (a[COM + i] - b[COM + i]) - (_rotated(a, fm, i) - _rotated(b, fm, i))
        squared += delta * delta
    ax, ay, az, aw = a[ORIENTATION], a[ORIENTATION + 1], a[ORIENTATION + 2], a[ORIENTATION + 3]
    bx, by, bz, bw = b[ORIENTATION], b[ORIENTATION + 1], b[ORIENTATION + 2], b[ORIENTATION + 3]
    # The vector part of b^-1 a: the sine of half the angle between them (exact near 0).
    vx = bw * ax - bx * aw - by * az + bz * ay
    vy = bw * ay - by * aw - bz * ax + bx * az
    vz = bw * az - bz * aw - bx * ay + by * ax
    sine = math.sqrt(vx * vx + vy * vy + vz * vz)
    return math.sqrt(squared), 2.0 * math.asin(min(1.0, sine))


@numba.njit(**KERNEL_OPTIONS)
def _run_stages(
    fm,
    n,
    d,
    old,
    final,
    scratch,
    command,
    work,
    stages,
    hoist_mode,
    drum_speed,
    dt,
    trolley_speed,
    bridge_speed,
    prescribed,
    braking,
    track_last,
    peaks,
    keep_peaks,
):
    """The stages (fractions of ``dt``) from ``old`` into ``final``, the ones between in
    ``scratch`` (2, record size); the command, the model's limits and the heights are as they
    were after it. Returns the first failed stage's (status, span or drum end, value)."""
    drum_limit = fm[MAX_DRUM_ACCELERATION]
    trolley_limit = fm[MAX_TROLLEY_ACCELERATION]
    bridge_limit = fm[MAX_BRIDGE_ACCELERATION]
    s0 = old[DRUM_SPEED_NOW]
    deceleration = fm[BRAKE_DECELERATION]
    target = follow(drum_speed, s0, fm[MAX_DRUM_SPEED], drum_limit * dt)
    b0 = old[BRIDGE_SPEED]
    bridge_target = follow(bridge_speed, b0, fm[MAX_BRIDGE_SPEED], bridge_limit * dt)
    t0 = old[TROLLEY_SPEED]
    trolley_target = follow(trolley_speed, t0, fm[MAX_TROLLEY_SPEED], trolley_limit * dt)
    z0 = centroid_height(old, fm)
    v0 = centroid_z_rate(old, fm)
    z1 = command[CMD_HEIGHT]
    v1 = command[CMD_HOIST_SPEED]
    brake_command = command[CMD_BRAKE]
    tracking = command[CMD_TRACK]
    command[CMD_TRACK] = 0.0
    if prescribed > 0.5:
        command[CMD_BRAKE] = -1.0  # the brake's ramp is prescribed too
    status, where, value = STEP_OK, -1, 0.0
    ratios = FIXED_SIZE + RATIOS * 2 * n  # the spans' tension ratios in a record
    last = stages.shape[0] - 1
    tau = 0.0
    current = old
    for k in range(stages.shape[0]):
        c = stages[k]
        tau += c
        if braking > 0.5:
            request = s0 - math.copysign(min(abs(s0), deceleration * tau * dt), s0)
        else:
            request = s0 + tau * (target - s0)
        if hoist_mode > 0.5:
            # The cubic Hermite through (z0, v0) and (z1, v1), at tau.
            u = 1.0 - tau
            command[CMD_HEIGHT] = (
                (1.0 + 2.0 * tau) * u * u * z0
                + tau * u * u * dt * v0
                + tau * tau * (3.0 - 2.0 * tau) * z1
                + tau * tau * (tau - 1.0) * dt * v1
            )
            command[CMD_HOIST_SPEED] = (
                (6.0 * tau * tau - 6.0 * tau) * (z0 - z1) / dt
                + (3.0 * tau * tau - 4.0 * tau + 1.0) * v0
                + (3.0 * tau * tau - 2.0 * tau) * v1
            )
        if prescribed > 0.5:
            # follow's largest change is the limit times the stage's signed h: infinite limits
            # of the stage's sign let the request through. The trolley stands still in a
            # composition (the caller's rule): its forward limit is kept.
            through = math.inf if c > 0.0 else -math.inf
            fm[MAX_DRUM_ACCELERATION] = through
            fm[MAX_BRIDGE_ACCELERATION] = through
            fm[MAX_TROLLEY_ACCELERATION] = trolley_limit if c > 0.0 else -math.inf
        elif braking > 0.5:
            request = drum_speed  # the step's brake ramps the drum down itself
        out = final if k == last else scratch[k % 2]
        if k == last:
            command[CMD_TRACK] = track_last
        status, where, value = drive_step(
            fm,
            n,
            d,
            current,
            out,
            command,
            work,
            hoist_mode,
            request,
            c * dt,
            t0 + tau * (trolley_target - t0),
            b0 + tau * (bridge_target - b0),
        )
        if k == 0 and prescribed < 0.5 and brake_command != 0.0:
            command[CMD_BRAKE] = 0.0  # engaged or released: the state holds it now
        if status != STEP_OK:
            break
        if keep_peaks > 0.5:
            for span in range(n):
                tension = out[TENSION] * out[ratios + span]
                if k == 0 or tension > peaks[span]:
                    peaks[span] = tension
        current = out
    fm[MAX_DRUM_ACCELERATION] = drum_limit
    fm[MAX_TROLLEY_ACCELERATION] = trolley_limit
    fm[MAX_BRIDGE_ACCELERATION] = bridge_limit
    command[CMD_HEIGHT] = z1
    command[CMD_HOIST_SPEED] = v1
    command[CMD_BRAKE] = brake_command
    command[CMD_TRACK] = tracking
    if status == STEP_OK:
        final[T] = old[T] + dt
        final[BRAKE] = 1.0 if braking > 0.5 else 0.0
    return status, where, value


@numba.njit(**KERNEL_OPTIONS)
def sized_step(
    fm,
    n,
    d,
    old,
    record,
    companion,
    scratch,
    command,
    work,
    stages,
    companion_stages,
    hoist_mode,
    drum_speed,
    dt,
    trolley_speed,
    bridge_speed,
    prescribed,
    braking,
    peaks,
):
    """The stages of one outer step from ``old`` into ``record``, then the companion's
    (``companion_stages``, all forward, through the step's own limits and brake) into
    ``companion``; ``scratch`` (2, record size) holds the stages between. ``prescribed``
    (1.0): every stage gets its speeds through limits that let them pass (a composition);
    else the step's own limits and brake act (substeps, all forward). ``braking``: the brake
    holds the drum this step. The command's height and rate are the outer step's end's.
    ``peaks`` (n,) gets each span's largest tension (N) over the stages' ends (a peak between
    the outer steps, an emergency stop's, is then not missed by the caller's sampling).

    Returns (status, span or drum end, value) of the first stage that failed (STEP_OK if
    none), the companion's status, and the hook position's (m) and the orientation's (rad)
    difference between the result and the companion."""
    tracking = command[CMD_TRACK]
    status, where, value = _run_stages(
        fm,
        n,
        d,
        old,
        record,
        scratch,
        command,
        work,
        stages,
        hoist_mode,
        drum_speed,
        dt,
        trolley_speed,
        bridge_speed,
        prescribed,
        braking,
        tracking,
        peaks,
        1.0,
    )
    if status != STEP_OK:
        return status, where, value, STEP_OK, math.inf, math.inf
    companion_status, _, _ = _run_stages(
        fm,
        n,
        d,
        old,
        companion,
        scratch,
        command,
        work,
        companion_stages,
        hoist_mode,
        drum_speed,
        dt,
        trolley_speed,
        bridge_speed,
        0.0,
        braking,
        0.0,
        peaks,
        0.0,
    )
    if companion_status != STEP_OK:
        return status, where, value, companion_status, math.inf, math.inf
    position, angle = differences(record, companion, fm)
    return status, where, value, companion_status, position, angle
