"""The contact pattern of a walk beside the human one: each foot's share of the cycle in
stance, double support, the four gait events, and the peak vertical ground reaction force.

A foot is in stance while its contact spheres carry more than STANCE_LOAD (N, vertical,
summed over the foot): the load at which :mod:`.phases` counts a sphere as loaded. A
swing is a time of at least MIN_SWING without stance; shorter ones are bounces, which
count against stance but are no events. Cycles run from one right heel strike (the end of
a right swing) to the next; the first ``settle`` complete cycles of a run are left out.
The events are fractions of their cycle after its right heel strike:

    LTO  left toe-off      the start of the cycle's left swing (the first one to end in
                           it; negative if it starts before the right heel strike)
    LHS  left heel strike  its end
    RTO  right toe-off     the start of the next right swing

The human pattern is that of the data's events by Zeni's method on this model
(:func:`.reference_fit.zeni_events`): right heel strike at 0, the data's definition.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..legs import SIDES
from ..model import GeneratedModel
from .body import body_mass, body_weight, foot_forces
from .phases import LOAD_THRESHOLD
from .reference import FourierGait, fourier_basis
from .reference_fit import FitSettings, zeni_events

STANCE_LOAD = LOAD_THRESHOLD  # N
EVENTS = ("LTO", "LHS", "RTO")
MIN_SWING = 0.15  # s: a foot unloaded for less is bouncing, not swinging
HUMAN_PEAK_VERTICAL_BW = 1.2  # body weights, level walking (Winter 2009, ch. 5)
# The typical two-humped vertical GRF of level walking at 1.2–1.4 m/s, as a range over
# the stance (fraction of stance, lowest and highest body weights): peaks of 1.1–1.25 BW
# at loading response and terminal stance, a mid-stance valley of 0.7–0.8 BW (Winter 2009,
# ch. 5; Perry & Burnfield 2010). A sketch from those ranges, not one subject's curve.
HUMAN_VERTICAL_GRF_KNOTS = (
    (0.0, 0.0, 0.0),
    (0.22, 1.1, 1.25),
    (0.5, 0.7, 0.8),
    (0.78, 1.1, 1.25),
    (1.0, 0.0, 0.0),
)
HUMAN_GRF_HARMONICS = 24  # of :func:`human_vertical_grf`: within 0.002 BW of the sketch


@dataclass(frozen=True)
class ContactPattern:
    """Fractions of the gait cycle (0–1) and forces in body weights; ``cycles`` how many
    cycles the means are over (0 for the human pattern)."""

    stance: dict[str, float]  # "r", "l": share of the cycle in stance
    double_support: float  # share of the cycle with both feet in stance
    events: dict[str, float]  # EVENTS, fraction of the cycle after right heel strike
    peak_vertical_bw: dict[str, float | None]  # "r", "l"; None for the human pattern
    cycles: int

    def as_dict(self) -> dict:
        return asdict(self)

    def stance_interval(self, side: str) -> tuple[float, float]:
        """(heel strike, toe-off) of a foot, fractions of the cycle after right heel
        strike; the left foot's toe-off falls in the next cycle (> 1)."""
        if side == "r":
            return 0.0, self.events["RTO"]
        return self.events["LHS"], 1.0 + self.events["LTO"]


# Normative healthy walking near 1.1 m/s, symmetric: each foot in stance for 63 % of the
# cycle, two double supports of 13 % (Perry & Burnfield 2010, ch. 1: stance 60 % and each
# double support 10 % at 1.37 m/s, both longer the slower the walk; Kirtley 2006, ch. 2).
# The data's own events are asymmetric (left stance about 70 %).
NORMATIVE_PATTERN = ContactPattern(
    {"r": 0.63, "l": 0.63}, 0.26, {"LTO": 0.13, "LHS": 0.50, "RTO": 0.63}, {"r": None, "l": None}, 0
)
# The human range of each kind of joint's peak moment in level walking, N m per kg of body
# mass (Winter 2009, ch. 5, natural cadence)
HUMAN_PEAK_MOMENTS = {"ankle": (1.3, 1.6), "knee": (0.4, 0.8), "hip": (0.6, 1.0)}


def human_pattern(model: GeneratedModel, data: FourierGait) -> ContactPattern:
    """The data's contact pattern, its events by Zeni's method on this model."""
    events, _ = zeni_events(model, data, FitSettings().tilt)
    T = data.period
    hs, to = events.heel_strike, events.toe_off
    stance = {s: ((to[s] - hs[s]) % T) / T for s in SIDES}
    lto, lhs, rto = to["l"] / T, hs["l"] / T, to["r"] / T
    return ContactPattern(
        stance, lto + (rto - lhs), {"LTO": lto, "LHS": lhs, "RTO": rto}, {s: None for s in SIDES}, 0
    )


def human_vertical_grf_band(stance_fraction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lowest, highest) typical human vertical GRF (body weights) at these fractions of
    the stance (0 heel strike, 1 toe-off; NaN outside): HUMAN_VERTICAL_GRF_KNOTS joined by
    half cosines, so that the peaks and the valley are smooth."""
    knots = np.array(HUMAN_VERTICAL_GRF_KNOTS)
    s = np.asarray(stance_fraction, dtype=float)
    segment = np.clip(np.searchsorted(knots[:, 0], s, side="right") - 1, 0, len(knots) - 2)
    a, b = knots[segment], knots[segment + 1]
    blend = (1 - np.cos(np.pi * (s - a[..., 0]) / (b[..., 0] - a[..., 0]))) / 2
    inside = (s >= 0) & (s <= 1)
    return tuple(
        np.where(inside, a[..., k] + (b[..., k] - a[..., k]) * blend, np.nan) for k in (1, 2)
    )


def human_vertical_grf(
    model: GeneratedModel,
    data: FourierGait,
    harmonics: int = HUMAN_GRF_HARMONICS,
    pattern: ContactPattern | None = None,
) -> FourierGait:
    """Each foot's typical human vertical GRF (body weights) over the data's cycle, rows
    SIDES: the middle of :func:`human_vertical_grf_band` over the foot's stance in
    ``pattern`` (default the data's own, :func:`human_pattern`), zero in its swing; a
    Fourier series of ``harmonics`` fit by least squares to 2,000 samples of the cycle."""
    human = human_pattern(model, data) if pattern is None else pattern
    period = data.period
    t = np.linspace(0.0, period, 2000, endpoint=False)
    rows = []
    for side in SIDES:
        heel_strike, toe_off = human.stance_interval(side)
        fraction = ((t / period - heel_strike) % 1.0) / (toe_off - heel_strike)
        low, high = human_vertical_grf_band(fraction)
        rows.append(np.nan_to_num((low + high) / 2))
    basis = fourier_basis(t, harmonics, period)[0]
    coefficients = np.linalg.lstsq(basis.T, np.array(rows).T, rcond=None)[0].T
    return FourierGait(SIDES, coefficients, period)


def human_grf_error(
    model: GeneratedModel, run: dict, data: FourierGait, pattern: ContactPattern = NORMATIVE_PATTERN
) -> np.ndarray:
    """Σ over the feet of (vertical GRF − :func:`human_vertical_grf` over ``pattern``)², BW²,
    at each sample of a ``run`` (``t``, ``f`` as ClosedLoop.run gives them): the gait
    problem's contact integrand, along a simulation."""
    weight = body_weight(model)
    vertical = np.array([foot_forces(model, run, side)[1] for side in SIDES]) / weight
    target = human_vertical_grf(model, data, pattern=pattern).sample(run["t"])
    return np.sum((vertical - target) ** 2, axis=0)


def swings(loaded: np.ndarray, t: np.ndarray) -> list[tuple[int, int]]:
    """(first, end) sample indices of each unloaded run of at least MIN_SWING s: the
    foot's swings. Shorter ones are bounces, not swings; they count against stance."""
    change = np.diff(np.r_[1, loaded.astype(int), 1])
    offs, ons = np.flatnonzero(change == -1), np.flatnonzero(change == 1)
    return [(a, b) for a, b in zip(offs, ons) if 0 < a and b < len(t) and t[b] - t[a] >= MIN_SWING]


def contact_pattern(model: GeneratedModel, run: dict, settle: int = 1) -> ContactPattern | None:
    """The contact pattern of a simulation ``run`` (``t``, ``f`` as ClosedLoop.run gives
    them), averaged over its complete cycles after the first ``settle``; None if it has
    none (too short, fallen, or a foot that never leaves the ground)."""
    t = run["t"]
    weight = body_weight(model)
    vertical = {s: foot_forces(model, run, s)[1] for s in SIDES}
    loaded = {s: vertical[s] > STANCE_LOAD for s in SIDES}
    spans = {s: swings(loaded[s], t) for s in SIDES}
    right = spans["r"][settle:]
    shares, events, peaks = [], [], []
    for (_, begin), (rto, end) in zip(right[:-1], right[1:]):
        left = [swing for swing in spans["l"] if begin < swing[1] < end]
        if not left:
            return None
        lto, lhs = left[0]
        span = slice(begin, end)
        both = loaded["r"][span] & loaded["l"][span]
        shares.append([loaded["r"][span].mean(), loaded["l"][span].mean(), both.mean()])
        events.append([(t[i] - t[begin]) / (t[end] - t[begin]) for i in (lto, lhs, rto)])
        peaks.append([vertical[s][span].max() / weight for s in SIDES])
    if not shares:
        return None
    right_share, left_share, double = np.mean(shares, axis=0)
    return ContactPattern(
        {"r": float(right_share), "l": float(left_share)},
        float(double),
        dict(zip(EVENTS, np.mean(events, axis=0).tolist())),
        dict(zip(SIDES, np.max(peaks, axis=0).tolist())),
        len(shares),
    )


def peak_moments(model: GeneratedModel, run: dict) -> dict[str, float]:
    """Largest |joint moment| of each actuated joint over the run, N m per kg of body mass
    (human walking: about 1.3–1.6 at the ankle, 0.6–1.0 at the hip; Winter 2009, ch. 5;
    Perry & Burnfield 2010)."""
    mass = body_mass(model)
    return dict(zip(model.actuated, (np.abs(run["tau"]).max(axis=1) / mass).tolist()))


def describe(pattern: ContactPattern | None, human: ContactPattern) -> str:
    """One line: stance, double support, events and peak force beside the human's."""
    if pattern is None:
        return "contact pattern: no complete steady cycle"
    percent = lambda value: f"{100 * value:.1f}"  # noqa: E731
    events = ", ".join(
        f"{e} {percent(pattern.events[e])} ({percent(human.events[e])})" for e in EVENTS
    )
    return (
        f"contact over {pattern.cycles} cycles, % of the cycle (human): stance right "
        f"{percent(pattern.stance['r'])} ({percent(human.stance['r'])}), left "
        f"{percent(pattern.stance['l'])} ({percent(human.stance['l'])}), double support "
        f"{percent(pattern.double_support)} ({percent(human.double_support)}); {events}; "
        f"peak vertical GRF right {pattern.peak_vertical_bw['r']:.2f}, left "
        f"{pattern.peak_vertical_bw['l']:.2f} BW ({HUMAN_PEAK_VERTICAL_BW:g})"
    )
