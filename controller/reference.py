"""Reference gait: periodic Fourier series of joint angles (and, optionally, of the base).

    angle(t) = r t + a0 + Σ_{k=1..K} a_k cos(k ω t) + b_k sin(k ω t),   ω = 2π / period

with analytic first and second derivatives. The rate r is zero for every angle; only a
fitted reference's pelvis_tx row has one (the mean forward speed, m/s).

Two references ship in ``data/``:

* ``reference_gait_fourier.csv``: the seed paper's 8-harmonic fits of healthy gait (Bovi
  et al. 2011), period 1.12 s, t = 0 at right heel strike, angles in rad, OpenSim signs;
  the file's header carries the provenance. "The data" everywhere in biogait.
* ``reference_gait_consistent.csv``: the same form fitted by ``biogait fit-reference`` so
  that the feet meet level ground on this model (:mod:`.reference_fit`); its header states
  how, and how far it is from the data. It also has the pelvis rows (tilt, tx, ty), which
  give the simulation a consistent initial state.

A controller's reference may also hold a row named TILT_OSCILLATION: the periodic part of
its tilt reference, θ_ref(t) = θ_set + θ̃(t) (:mod:`.control_law`); without one, θ̃ = 0
and the tilt set point is the paper's constant.

A file is '#' comment lines, a header ``coordinate,a0..aK,b1..bK[,rate]`` and one row per
coordinate.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from ..atomic import signature_line, write_text_atomically
from ..input_files import InputFileError, read_text
from ..legs import data_names
from .limits import MAX_COEFFICIENT
from .spline import cubic_pieces, interpolating_control_points, spline_basis, spline_samples

DATA_DIR = Path(__file__).resolve().parent / "data"
RAW_REFERENCE = DATA_DIR / "reference_gait_fourier.csv"
CONSISTENT_REFERENCE = DATA_DIR / "reference_gait_consistent.csv"
RAW_PERIOD = 1.12  # s, the data's gait cycle (w = 25 pi / 14 rad/s)
TILT_OSCILLATION = "tilt_oscillation"  # row of θ̃(t), rad: the tilt reference about θ_set


def fourier_basis(t, harmonics: int, period: float, xp=np):
    """Basis rows (value, first and second time derivative), each of length 2K+1, such that
    angle(t) = coefficients @ value for coefficients ordered a0, a1..aK, b1..bK. ``xp`` is
    the math module: numpy for numbers, casadi for a symbolic t (then column vectors).
    With numpy, t may be an array of times: each basis is then (2K+1) × len(t)."""
    omega = 2 * np.pi / period
    rate = np.arange(1, harmonics + 1) * omega
    if xp is np:
        t = np.asarray(t, dtype=float)
        rate = rate.reshape(rate.shape + (1,) * t.ndim)  # one column per time
        cos, sin = np.cos(rate * t), np.sin(rate * t)
        cat = np.concatenate
        zero, one = np.zeros((1,) + t.shape), np.ones((1,) + t.shape)
    else:  # two trigonometric calls, the higher harmonics by the angle-addition formulas
        c1, s1 = xp.cos(omega * t), xp.sin(omega * t)
        cos, sin = [c1], [s1]
        for _ in range(1, harmonics):
            ck, sk = cos[-1], sin[-1]
            cos.append(ck * c1 - sk * s1)
            sin.append(sk * c1 + ck * s1)
        cos, sin = xp.vertcat(*cos), xp.vertcat(*sin)
        rate, zero, one = xp.DM(rate), xp.DM.zeros(1), xp.DM.ones(1)

        def cat(parts):
            return xp.vertcat(*parts)

    value = cat([one, cos, sin])
    first = cat([zero, -rate * sin, rate * cos])
    second = cat([zero, -(rate**2) * cos, -(rate**2) * sin])
    return value, first, second


def shifted_coefficients(coefficients: np.ndarray, shift: float, period: float) -> np.ndarray:
    """The coefficients (rows × 2K+1, ordered a0, a1..aK, b1..bK) of τ ↦ f(shift + τ) for
    the series f of ``coefficients``: each harmonic's (a_k, b_k) turned by k·ω·shift
    (ω = 2π/period, shift in s). Exact, so a series is summed on a fixed grid of τ for any
    start time."""
    harmonics = (coefficients.shape[1] - 1) // 2
    turn = np.arange(1, harmonics + 1) * (2 * np.pi / period) * shift
    cos, sin = np.cos(turn), np.sin(turn)
    a, b = coefficients[:, 1 : harmonics + 1], coefficients[:, harmonics + 1 :]
    return np.hstack([coefficients[:, :1], a * cos + b * sin, b * cos - a * sin])


@dataclass(frozen=True)
class Reference:
    """A periodic reference gait, linear in its parameters: per coordinate, ``coefficients``
    (rows × m) weigh the m functions of :meth:`basis`, plus ``rates`` × t (n, the linear term;
    zeros unless given); period in s. :class:`FourierGait` and :class:`SplineGait` are its
    two forms. The controller reads a reference only through :meth:`samples` (values and
    both derivatives at the times it needs), so either form serves it alike."""

    coordinates: tuple[str, ...]
    coefficients: np.ndarray
    period: float
    rates: np.ndarray = field(default=None)

    def __post_init__(self):
        if self.rates is None:
            object.__setattr__(self, "rates", np.zeros(len(self.coordinates)))

    def basis(self, times):
        """(value, first, second): the m basis functions and their time derivatives at
        ``times`` (s), each m × len(times)."""
        raise NotImplementedError

    def _like(self, coordinates, coefficients, rates) -> Reference:
        return type(self)(tuple(coordinates), coefficients, self.period, rates)

    def renamed(self, names: dict[str, str]) -> Reference:
        """This reference with each row ``name`` in ``names`` called ``names[name]``."""
        return self._like(
            [names.get(c, c) for c in self.coordinates], self.coefficients, self.rates
        )

    def evaluate(self, t: float):
        """(angles, velocities, accelerations) at time t (s), each of length n (rad or m,
        per s, per s²)."""
        value, first, second = (np.asarray(b)[:, 0] for b in self.basis(np.array([t])))
        C = self.coefficients
        return C @ value + self.rates * t, C @ first + self.rates, C @ second

    def sample(self, times) -> np.ndarray:
        """Angles at many times (s): an (n × len(times)) array, rad or m."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        return self.coefficients @ self.basis(times)[0] + self.rates[:, None] * times

    def samples(self, times) -> np.ndarray:
        """Values, first and second time derivatives of every row at ``times`` (s),
        stacked: (3·rows × len(times)), what the control law reads."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        value, first, second = self.basis(times)
        C, r = self.coefficients, self.rates[:, None]
        return np.vstack([C @ value + r * times, C @ first + r, C @ second])

    def sampler(self, offsets) -> callable:
        """A function t0 ↦ :meth:`samples` at t0 + ``offsets`` (s), for one grid of offsets
        sampled at many starts (the closed loop's chunks)."""
        offsets = np.asarray(offsets, dtype=float)
        return lambda start: self.samples(start + offsets)

    def select(self, coordinates) -> Reference:
        rows = [self.coordinates.index(c) for c in coordinates]
        return self._like(coordinates, self.coefficients[rows], self.rates[rows])

    def controller_rows(self, joints) -> Reference:
        """The rows the controller tracks: the joints', then TILT_OSCILLATION's (zeros if
        this reference has none); made once per ``joints`` (the closed loop asks for them
        every chunk of updates)."""
        key = tuple(joints)
        if key not in self._controller_rows:
            self._controller_rows[key] = self._made_controller_rows(key)
        return self._controller_rows[key]

    @cached_property
    def _controller_rows(self) -> dict:
        return {}

    def _made_controller_rows(self, joints: tuple[str, ...]) -> Reference:
        rows = self.select(joints)
        tilt = (
            self.select([TILT_OSCILLATION]).coefficients
            if self.has([TILT_OSCILLATION])
            else np.zeros((1, self.coefficients.shape[1]))
        )
        return self._like(
            tuple(joints) + (TILT_OSCILLATION,),
            np.vstack([rows.coefficients, tilt]),
            np.r_[rows.rates, 0.0],
        )

    def has(self, coordinates) -> bool:
        return all(c in self.coordinates for c in coordinates)


@dataclass(frozen=True)
class FourierGait(Reference):
    """Fourier series per coordinate: ``coefficients`` (n × 2K+1: a0, a1..aK, b1..bK)."""

    @property
    def harmonics(self) -> int:
        return (self.coefficients.shape[1] - 1) // 2

    def basis(self, times):
        return fourier_basis(np.asarray(times, dtype=float), self.harmonics, self.period)

    def sampler(self, offsets):
        """(The basis on the offsets computed once; each start turns the coefficients,
        :func:`shifted_coefficients`: the series summed on a fixed grid.)"""
        offsets = np.asarray(offsets, dtype=float)
        value, first, second = self.basis(offsets)
        r = self.rates[:, None]

        def at(start):
            C = shifted_coefficients(self.coefficients, start, self.period)
            return np.vstack([C @ value + r * (start + offsets), C @ first + r, C @ second])

        return at


@dataclass(frozen=True)
class SplineGait(Reference):
    """Periodic uniform cubic B-spline per coordinate: ``coefficients`` (n × N control
    points c_j) on knots t_j = j T/N, r(t) = Σ_j c_j β(t N/T − j), β the cubic B-spline
    (:mod:`.spline`). C², local (four control points at any t), and any periodic motion
    sampled on the knots is represented to the sampling's accuracy: the form of a reference
    derived from a collocated gait (:mod:`.derived_reference`)."""

    @property
    def knots(self) -> int:
        return self.coefficients.shape[1]

    def basis(self, times):
        return spline_basis(np.asarray(times, dtype=float), self.knots, self.period)

    @cached_property
    def pieces(self) -> np.ndarray:
        """The cubic of each knot interval (:func:`~.spline.cubic_pieces`), for sampling."""
        return cubic_pieces(self.coefficients)

    def samples(self, times) -> np.ndarray:
        return spline_samples(self.pieces, self.rates, times, self.period)

    def sample(self, times) -> np.ndarray:
        return self.samples(times)[: len(self.coordinates)]

    @classmethod
    def through(cls, coordinates, values: np.ndarray, period: float) -> SplineGait:
        """The spline through periodic ``values`` (rows × N, at the knots j T/N)."""
        return cls(tuple(coordinates), interpolating_control_points(values), period)


def fourier_header(harmonics: int, rate: bool) -> list[str]:
    """The header row of a reference file with K = ``harmonics``."""
    return (
        ["coordinate"]
        + [f"a{k}" for k in range(harmonics + 1)]
        + [f"b{k}" for k in range(1, harmonics + 1)]
        + (["rate"] if rate else [])
    )


def model_gait(model, path: Path = RAW_REFERENCE) -> FourierGait:
    """A Fourier gait file (by default the human data) for ``model``: the shipped files
    name their rows as the data does (OpenSim's coordinate names), and each such row is
    renamed to the model's coordinate of that role (:func:`~.legs.data_names`); other rows
    keep their names."""
    return load_fourier_csv(path).renamed(data_names(model))


def load_fourier_csv(path: Path = RAW_REFERENCE, period: float = RAW_PERIOD) -> FourierGait:
    """Read a Fourier-coefficient file (see the module docstring), checked against its
    header: columns ``coordinate,a0..aK,b1..bK[,rate]`` in that order, one row per
    coordinate, each named once, every value a finite number of magnitude at most
    :data:`~.limits.MAX_COEFFICIENT`. Problems raise
    :class:`~biogait.input_files.InputFileError`."""
    lines = [line for line in read_text(path).splitlines() if not line.startswith("#")]
    rows = [row for row in csv.reader(lines) if row]
    if not rows:
        raise InputFileError(path, "no header row (coordinate,a0..aK,b1..bK[,rate])")
    header, body = [cell.strip() for cell in rows[0]], rows[1:]
    has_rate = header[-1:] == ["rate"]
    harmonics = (len(header) - 1 - has_rate) // 2
    if header != fourier_header(harmonics, has_rate):
        raise InputFileError(
            path, f"header {','.join(header)!r} is not coordinate,a0..aK,b1..bK[,rate]"
        )
    if not body:
        raise InputFileError(path, "no coordinate rows")
    names, values = [], []
    for number, row in enumerate(body, start=2):
        name = row[0].strip()
        if len(row) != len(header):
            raise InputFileError(
                path, f"row {number} ({name!r}): {len(row)} columns, the header has {len(header)}"
            )
        if not name or name in names:
            raise InputFileError(
                path, f"row {number}: coordinate {name!r} " + ("named twice" if name else "unnamed")
            )
        try:
            numbers = [float(v) for v in row[1:]]
        except ValueError:
            raise InputFileError(path, f"row {number} ({name}): not all numbers") from None
        if not all(math.isfinite(v) for v in numbers):
            raise InputFileError(path, f"row {number} ({name}): a value is not finite")
        if max(abs(v) for v in numbers) > MAX_COEFFICIENT:
            raise InputFileError(
                path,
                f"row {number} ({name}): a value of magnitude "
                f"{max(abs(v) for v in numbers):g}; no number of a gait's "
                f"series exceeds {MAX_COEFFICIENT:g} (rad, m, m/s)",
            )
        names.append(name)
        values.append(numbers)
    values = np.array(values)
    coefficients = values[:, :-1] if has_rate else values
    rates = values[:, -1] if has_rate else None
    return FourierGait(tuple(names), coefficients, period, rates)


def write_fourier_csv(path: Path, reference: FourierGait, comments: list[str]):
    """Write ``reference`` in the file format above, ``comments`` as its '#' header (after
    biogait's signature), to a temporary name renamed into place."""
    lines = (
        [signature_line()]
        + [f"# {c}".rstrip() for c in comments]
        + [",".join(fourier_header(reference.harmonics, rate=True))]
    )
    for name, row, rate in zip(reference.coordinates, reference.coefficients, reference.rates):
        lines.append(",".join([name] + [f"{v:.10g}" for v in row] + [f"{rate:.10g}"]))
    write_text_atomically(Path(path), "\n".join(lines) + "\n")
