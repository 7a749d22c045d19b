"""Physical limits: what the simulation calls a fall, and the ranges a controller file's and
a reference file's numbers must lie in to describe a walk at all.

A fall (:mod:`.simulation`): the pelvis tilt outside :data:`TILT_LIMITS`, the pelvis lower
than :data:`MIN_PELVIS_HEIGHT`, or a state that is not finite. A file whose numbers put the
start beyond these limits, or ask the controller to hold the pelvis beyond them, describes
no walk, and is refused with the range in the message.
"""

from __future__ import annotations

import numpy as np

TILT_LIMITS = (np.deg2rad(-12.0), np.deg2rad(10.0))  # rad, pelvis tilt; outside: a fall
MIN_PELVIS_HEIGHT = 0.5  # m, pelvis height; below: a fall
MAX_PELVIS_HEIGHT = 3.0  # m, the highest start a 2.2 m subject's pelvis could have
MAX_ANGLE = np.pi  # rad, the largest joint angle (and reference angle) accepted
MAX_ANGULAR_SPEED = 100.0  # rad/s, the fastest joint or tilt speed at a start
MAX_SPEED = 20.0  # m/s, the fastest pelvis speed at a start (a sprinter's is 12)
MAX_POSITION = 1e4  # m, the farthest a start or a step may lie from the origin
PERIOD_RANGE = (0.2, 10.0)  # s, a gait cycle (human walking: about 0.9 to 1.6 s)
MAX_COEFFICIENT = 1e4  # the largest magnitude of any number in a reference file
SERIES_SAMPLES = 256  # samples over one cycle at which a reference's range is checked


def tilt_set_point_problem(value: float) -> str | None:
    """Why ``value`` (rad) cannot be the pelvis tilt set point θ_set (None if it can): it
    must lie strictly inside the fall limits."""
    low, high = TILT_LIMITS
    if low < value < high:
        return None
    return (
        f"the tilt set point must lie inside the fall limits ({low:.4f}, {high:.4f}) rad "
        f"= ({np.rad2deg(low):g}, {np.rad2deg(high):g}) deg; it is in rad"
    )


def angle_peaks(reference) -> np.ndarray:
    """Each row's largest |angle| (rad) of ``reference`` (a :class:`~.reference.Reference`
    of angles) over the cycle, at SERIES_SAMPLES samples: what MAX_ANGLE bounds."""
    times = np.linspace(0.0, reference.period, SERIES_SAMPLES, endpoint=False)
    return np.max(np.abs(reference.sample(times)), axis=1)


def angle_rows_problem(reference) -> str | None:
    """Why the rows of ``reference`` (a :class:`~.reference.Reference` of angles, rad)
    describe no gait (None if they may): a row that leaves ±MAX_ANGLE over the cycle
    (:func:`angle_peaks`)."""
    for name, peak in zip(reference.coordinates, angle_peaks(reference)):
        if not peak <= MAX_ANGLE:
            return (
                f"{name}: the series reaches {peak:.4g} rad over the cycle; an angle "
                f"stays within ±{MAX_ANGLE:.4f} rad (±180 deg)"
            )
    return None


def start_value_problem(kind: str, value: float, angle: bool, height: bool) -> str | None:
    """Why ``value`` cannot be a start state's position (``kind`` 'q') or speed ('qd') of a
    coordinate that is an ``angle``, the pelvis ``height`` or another translation."""
    if kind == "q":
        if angle:
            low, high, unit = -MAX_ANGLE, MAX_ANGLE, "rad"
        elif height:
            low, high, unit = MIN_PELVIS_HEIGHT, MAX_PELVIS_HEIGHT, "m (a fall below)"
        else:
            low, high, unit = -MAX_POSITION, MAX_POSITION, "m"
    else:
        limit = MAX_ANGULAR_SPEED if angle else MAX_SPEED
        low, high, unit = -limit, limit, "rad/s" if angle else "m/s"
    if low <= value <= high:
        return None
    return f"must lie in [{low:g}, {high:g}] {unit}"
