"""Reference gait: periodic Fourier series of the actuated joint angles.

    angle(t) = a0 + Σ_{k=1..K} a_k cos(k ω t) + b_k sin(k ω t),   ω = 2π / period

with analytic first and second derivatives. The shipped data (``data/
reference_gait_fourier.csv``) are the seed paper's 8-harmonic fits of healthy gait
(Bovi et al. 2011), period 1.12 s, t = 0 at right heel strike, angles in rad, OpenSim signs;
the file's header carries the provenance.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DATA_DIR = Path(__file__).resolve().parent / "data"
RAW_REFERENCE = DATA_DIR / "reference_gait_fourier.csv"
RAW_PERIOD = 1.12  # s, the data's gait cycle (w = 25 pi / 14 rad/s)


@dataclass(frozen=True)
class FourierGait:
    """Fourier series per coordinate: ``cos_coefficients`` (n × K+1, a0..aK) and
    ``sin_coefficients`` (n × K, b1..bK), period in s."""

    coordinates: tuple[str, ...]
    cos_coefficients: np.ndarray
    sin_coefficients: np.ndarray
    period: float

    @property
    def harmonics(self) -> int:
        return self.sin_coefficients.shape[1]

    def evaluate(self, t, xp=np):
        """(angles, velocities, accelerations) at time t (s), each of length n (rad,
        rad/s, rad/s²). ``xp`` is the math module: numpy, or casadi for symbolic t."""
        omega = 2 * np.pi / self.period
        rate = np.arange(1, self.harmonics + 1) * omega  # k ω
        a0, a, b = self.cos_coefficients[:, 0], self.cos_coefficients[:, 1:], self.sin_coefficients
        if xp is np:
            cos, sin = np.cos(rate * t), np.sin(rate * t)
            dot = np.dot
        else:
            cos = xp.vertcat(*[xp.cos(r * t) for r in rate])
            sin = xp.vertcat(*[xp.sin(r * t) for r in rate])
            rate, dot = xp.DM(rate), xp.mtimes
        angle = a0 + dot(a, cos) + dot(b, sin)
        velocity = dot(b, rate * cos) - dot(a, rate * sin)
        acceleration = -dot(a, rate ** 2 * cos) - dot(b, rate ** 2 * sin)
        return angle, velocity, acceleration

    def select(self, coordinates) -> "FourierGait":
        rows = [self.coordinates.index(c) for c in coordinates]
        return FourierGait(tuple(coordinates), self.cos_coefficients[rows],
                           self.sin_coefficients[rows], self.period)


def load_fourier_csv(path: Path = RAW_REFERENCE, period: float = RAW_PERIOD) -> FourierGait:
    """Read a Fourier-coefficient file: '#' comment lines, then a header
    ``coordinate,a0..aK,b1..bK`` and one row per coordinate."""
    with open(path, newline="") as handle:
        rows = list(csv.reader(line for line in handle if not line.startswith("#")))
    header, body = rows[0], rows[1:]
    n_cos = sum(1 for h in header if h.startswith("a"))
    values = np.array([[float(v) for v in row[1:]] for row in body])
    return FourierGait(tuple(row[0] for row in body), values[:, :n_cos], values[:, n_cos:],
                       period)
