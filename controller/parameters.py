"""Controller parameter files (TOML): gains, tilt set point and balance distribution
coefficients (BDC), loaded into a validated object.

Problems raise :class:`ControllerFileError`, one line naming the file, field and value.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..atomic import signature_line, write_text_atomically
from ..input_files import InputFileError, read_text
from ..legs import joint_kind, joint_side
from .limits import (
    PERIOD_RANGE,
    SERIES_SAMPLES,
    TILT_LIMITS,
    angle_rows_problem,
    tilt_set_point_problem,
)
from .reference import DATA_DIR, TILT_OSCILLATION, FourierGait, Reference, SplineGait

BASELINE = DATA_DIR / "baseline.toml"
# Controllers shipped with the package, by name: the paper's baseline; the baseline's gains
# on the gait of `biogait optimize`; and the controller `biogait optimize --robust` chose
# for that gait (each file says the command that made it).
SHIPPED = {
    "baseline": BASELINE,
    "optimized": DATA_DIR / "optimized.toml",
    "robust": DATA_DIR / "robust.toml",
}
PHASES = ("early_stance", "mid_stance", "terminal_stance", "swing")
# Legs that must carry no BDC in a phase (in swing): the right leg's swing is "swing".
SWING_LEG = {"mid_stance": "l", "swing": "r"}
GAIN_BOUNDS = (0.0, 1e4)  # the paper's bounds on every gain (1/s^2 or 1/s)
SPLINE_FORM = "spline"  # [reference] form = "spline": periodic cubic B-spline control points
MIN_KNOTS = 4  # the fewest control points of a spline reference


def carries_balance(model, joint: str, phase: str) -> bool:
    """Whether ``joint`` of ``model`` may take a balance distribution coefficient in
    ``phase``: knees never do (the paper), nor the joints of a leg in swing."""
    swinging = phase in SWING_LEG and joint_side(model, joint) == SWING_LEG[phase]
    return joint_kind(model, joint) != "knee" and not swinging


class ControllerFileError(ValueError):
    def __init__(self, path, field: str, value, problem: str):
        shown = "" if value is None else f" = {value!r}"
        super().__init__(f"{path}: {field}{shown}: {problem}")


@dataclass(frozen=True)
class ControllerParameters:
    """Gains (Λp, Λd per actuated joint, 1/s² and 1/s), tilt gains and set point (rad), and
    ``bdc`` (n_actuated × 4): column j holds the coefficients of PHASES[j]."""

    joints: tuple[str, ...]
    kp: np.ndarray
    kd: np.ndarray
    kp_tilt: float
    kd_tilt: float
    tilt_target: float
    bdc: np.ndarray
    source: str = ""
    reference: Reference | None = None  # the joints' (and θ̃'s) reference, if given
    initial_state: dict | None = None  # {"q": {coordinate: value}, "qd": {...}}, if given

    @property
    def start_ground(self):
        """The ground the [initial_state] stands on (:mod:`.ground`; level by default)."""
        from .ground import LEVEL, parse_ground

        spec = (self.initial_state or {}).get("ground")
        return LEVEL if spec is None else parse_ground(spec)

    @property
    def start_subject(self):
        """The subject the [initial_state] was made for (None: the shipped model's)."""
        from ..anthropometry import parse_subject

        spec = (self.initial_state or {}).get("subject")
        return None if spec is None else parse_subject(spec)

    def start_state(self, coordinates) -> np.ndarray | None:
        """x0 = (q, q̇) in the given coordinate order from the file's [initial_state] (None
        if it has none); every coordinate is required, and no other."""
        if self.initial_state is None:
            return None
        values = []
        for key in ("q", "qd"):
            for name in self.initial_state[key]:
                if name not in coordinates:
                    raise ControllerFileError(
                        self.source,
                        f"initial_state.{key}.{name}",
                        None,
                        f"not a coordinate of the model (coordinates: {', '.join(coordinates)})",
                    )
            for name in coordinates:
                if name not in self.initial_state[key]:
                    raise ControllerFileError(
                        self.source, f"initial_state.{key}.{name}", None, "missing"
                    )
                values.append(self.initial_state[key][name])
        return np.array(values)

    def named(self) -> dict:
        """The controller as named fields (for metrics.json): gains per joint (1/s², 1/s),
        tilt gains, the tilt set point (rad) and the BDCs per phase and joint."""
        return {
            "kp": dict(zip(self.joints, self.kp.tolist())),
            "kd": dict(zip(self.joints, self.kd.tolist())),
            "kp_tilt": float(self.kp_tilt),
            "kd_tilt": float(self.kd_tilt),
            "tilt_target": float(self.tilt_target),
            "bdc": {
                phase: {joint: float(v) for joint, v in zip(self.joints, self.bdc[:, j]) if v}
                for j, phase in enumerate(PHASES)
            },
        }

    def vector(self) -> np.ndarray:
        """The flat controller vector, in the order of :class:`ParameterLayout`."""
        return np.concatenate(
            [self.kp, self.kd, [self.kp_tilt, self.kd_tilt, self.tilt_target], self.bdc.T.ravel()]
        )

    @classmethod
    def from_vector(cls, joints: tuple[str, ...], c, **fields) -> ControllerParameters:
        """The inverse of :meth:`vector` for the actuated ``joints``; ``fields`` gives the
        rest (source, reference, initial_state)."""
        layout, c = ParameterLayout(len(joints)), np.asarray(c, dtype=float)
        if len(c) != layout.size:
            raise ValueError(
                f"a controller vector of {len(c)} entries; {len(joints)} joints need {layout.size}"
            )
        return cls(
            joints=tuple(joints),
            kp=c[layout.kp].copy(),
            kd=c[layout.kd].copy(),
            kp_tilt=float(c[layout.kp_tilt]),
            kd_tilt=float(c[layout.kd_tilt]),
            tilt_target=float(c[layout.tilt_target]),
            bdc=c[layout.bdc].reshape(len(PHASES), len(joints)).T.copy(),
            **fields,
        )


def with_gains(params: ControllerParameters, donor: ControllerParameters) -> ControllerParameters:
    """``params`` with the joint and tilt gains (Λp, Λd, Λp_u, Λd_u) of ``donor``; the tilt
    set point, BDCs, reference and start state stay ``params``'s."""
    return replace(
        params,
        kp=donor.kp,
        kd=donor.kd,
        kp_tilt=donor.kp_tilt,
        kd_tilt=donor.kd_tilt,
        source=f"{params.source} with the gains of {donor.source}",
    )


def controller_path(name_or_path: str | Path | None) -> Path:
    """The file of a shipped controller's name (see SHIPPED), or the path given; None is
    the baseline."""
    if name_or_path is None:
        return BASELINE
    if str(name_or_path).strip() == "":
        raise ControllerFileError(
            "''",
            "file",
            None,
            f"no controller file named (an empty name; shipped: {', '.join(SHIPPED)})",
        )
    return SHIPPED.get(str(name_or_path), Path(name_or_path))


@dataclass(frozen=True)
class ParameterLayout:
    """Where each parameter lives in the flat controller vector c of
    :meth:`ControllerParameters.vector`, for ``n_joints`` actuated joints (model order):

        c = (Λp per joint (1/s²), Λd per joint (1/s), Λp_u (1/s²), Λd_u (1/s), θ_set (rad),
             the BDCs phase by phase: n_joints for each of PHASES)

    The first 2 n_joints + 2 entries are the gains (:attr:`gains`)."""

    n_joints: int

    @property
    def kp(self) -> slice:
        return slice(0, self.n_joints)

    @property
    def kd(self) -> slice:
        return slice(self.n_joints, 2 * self.n_joints)

    @property
    def kp_tilt(self) -> int:
        return 2 * self.n_joints

    @property
    def kd_tilt(self) -> int:
        return 2 * self.n_joints + 1

    @property
    def tilt_target(self) -> int:
        return 2 * self.n_joints + 2

    @property
    def gains(self) -> slice:
        """Λp and Λd of every joint, then Λp_u and Λd_u."""
        return slice(0, 2 * self.n_joints + 2)

    @property
    def n_gains(self) -> int:
        return self.gains.stop

    @property
    def tilt_gains(self) -> slice:
        """Λp_u and Λd_u."""
        return slice(2 * self.n_joints, 2 * self.n_joints + 2)

    @property
    def bdc(self) -> slice:
        return slice(2 * self.n_joints + 3, self.size)

    @property
    def size(self) -> int:
        return 2 * self.n_joints + 3 + self.n_joints * len(PHASES)

    def bdc_index(self, joint: int, phase: int) -> int:
        """Index of the BDC of actuated joint ``joint`` in phase PHASES[``phase``]."""
        return self.bdc.start + phase * self.n_joints + joint


def load_controller(path: Path | str, model) -> ControllerParameters:
    """Read and validate a controller file for ``model`` (a GeneratedModel: its actuated
    joints, in its order, and their roles)."""
    path = Path(path)
    joints = tuple(model.actuated)

    def fail(field, value, problem):
        raise ControllerFileError(path, field, value, problem)

    try:
        data = tomllib.loads(read_text(path))
    except InputFileError as err:
        raise ControllerFileError(err.path, "file", None, err.problem) from None
    except tomllib.TOMLDecodeError as err:
        fail("toml", str(err).split("\n")[0], "TOML syntax error")
    for key in sorted(data):
        if key not in ("gains", "bdc", "reference", "initial_state"):
            fail(key, None, "unknown section")
    gains = data.get("gains")
    if not isinstance(gains, dict):
        fail("gains", gains, "missing section")

    def number(value, field):
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            fail(field, value, "must be a finite number")
        return float(value)

    def gain(value, field):
        value = number(value, field)
        if not GAIN_BOUNDS[0] <= value <= GAIN_BOUNDS[1]:
            fail(
                field,
                value,
                f"gains must lie in [{GAIN_BOUNDS[0]:g}, {GAIN_BOUNDS[1]:g}] (the paper's bounds)",
            )
        return value

    for key in sorted(gains):
        if key not in ("kp", "kd", "kp_tilt", "kd_tilt", "tilt_target"):
            fail(f"gains.{key}", gains[key], "unknown field")
    vectors = {}
    for key in ("kp", "kd"):
        if key not in gains:
            fail(f"gains.{key}", None, "missing")
        values = gains[key]
        if isinstance(values, list):
            fail(
                f"gains.{key}",
                None,
                "a list would be matched to the joints by position; "
                f"give a table of joint = gain ({', '.join(joints)})",
            )
        if not isinstance(values, dict):
            fail(f"gains.{key}", values, f"must be a table of joint = gain ({', '.join(joints)})")
        for joint in values:
            if joint not in joints:
                fail(
                    f"gains.{key}.{joint}",
                    values[joint],
                    f"not an actuated joint of the model (joints: {', '.join(joints)})",
                )
        for joint in joints:
            if joint not in values:
                fail(f"gains.{key}.{joint}", None, "missing")
        vectors[key] = np.array([gain(values[joint], f"gains.{key}.{joint}") for joint in joints])
    scalars = {}
    for key in ("kp_tilt", "kd_tilt", "tilt_target"):
        if key not in gains:
            fail(f"gains.{key}", None, "missing")
        scalars[key] = (
            number(gains[key], f"gains.{key}")
            if key == "tilt_target"
            else gain(gains[key], f"gains.{key}")
        )
    problem = tilt_set_point_problem(scalars["tilt_target"])
    if problem:
        fail("gains.tilt_target", scalars["tilt_target"], problem)

    bdc_table = data.get("bdc")
    if not isinstance(bdc_table, dict):
        fail("bdc", bdc_table, "missing section")
    bdc = np.zeros((len(joints), len(PHASES)))
    for key in sorted(bdc_table):
        if key not in PHASES:
            fail(f"bdc.{key}", None, f"unknown phase (phases: {', '.join(PHASES)})")
    for j, phase in enumerate(PHASES):
        entries = bdc_table.get(phase)
        if not isinstance(entries, dict):
            fail(f"bdc.{phase}", entries, "missing table of joint = coefficient")
        for joint, value in entries.items():
            field = f"bdc.{phase}.{joint}"
            if joint not in joints:
                fail(field, value, f"unknown joint (joints: {', '.join(joints)})")
            value = number(value, field)
            if not 0 <= value <= 1:
                fail(field, value, "must lie in [0, 1]")
            if not carries_balance(model, joint, phase) and value != 0:
                fail(
                    field,
                    value,
                    "knees and the joints of a leg in swing get no balance coefficient",
                )
            bdc[joints.index(joint), j] = value
        total = bdc[:, j].sum()
        if abs(total - 1) > 1e-3:
            fail(f"bdc.{phase}", round(total, 6), "coefficients must sum to 1")
    reference = _reference_section(
        data.get("reference"), joints, fail, number, scalars["tilt_target"]
    )
    initial = _initial_state_section(data.get("initial_state"), fail, number)
    return ControllerParameters(
        joints=tuple(joints),
        kp=vectors["kp"],
        kd=vectors["kd"],
        bdc=bdc,
        source=str(path),
        reference=reference,
        initial_state=initial,
        **scalars,
    )


def _reference_section(table, joints, fail, number, tilt_target: float) -> Reference | None:
    """[reference]: ``period`` (s, in PERIOD_RANGE), the ``form`` (default Fourier) and, per
    joint, its Fourier coefficients a0, a1..aK, b1..bK, or with ``form = "spline"`` the N
    control points of a periodic cubic B-spline (rad; the reference within ±MAX_ANGLE);
    optionally the same for TILT_OSCILLATION, θ̃ of the tilt reference (θ_set + θ̃ inside
    the fall limits)."""
    if table is None:
        return None
    if not isinstance(table, dict):
        fail("reference", table, "must be a table")
    period = number(table.get("period"), "reference.period")
    if not PERIOD_RANGE[0] <= period <= PERIOD_RANGE[1]:
        fail(
            "reference.period",
            period,
            f"a gait cycle lies in [{PERIOD_RANGE[0]:g}, {PERIOD_RANGE[1]:g}] s",
        )
    for key in sorted(table):
        if key not in ("period", "form", TILT_OSCILLATION) and key not in joints:
            fail(
                f"reference.{key}",
                None,
                f"unknown joint (joints: {', '.join(joints)}; or {TILT_OSCILLATION})",
            )
    form = table.get("form", "fourier")
    if form not in ("fourier", SPLINE_FORM):
        fail("reference.form", form, f"must be 'fourier' (the default) or {SPLINE_FORM!r}")
    spline = form == SPLINE_FORM
    rows = []
    names = tuple(joints) + ((TILT_OSCILLATION,) if TILT_OSCILLATION in table else ())
    for joint in names:
        values = table.get(joint)
        field = f"reference.{joint}"
        if spline and (not isinstance(values, list) or len(values) < MIN_KNOTS):
            fail(
                field,
                None if not isinstance(values, list) else len(values),
                f"must be a list of at least {MIN_KNOTS} spline control points",
            )
        if not spline and (not isinstance(values, list) or len(values) % 2 != 1):
            fail(field, values, "must be a list of 2K+1 Fourier coefficients")
        if rows and len(values) != len(rows[0]):
            fail(field, len(values), f"coefficients, the other joints have {len(rows[0])}")
        rows.append([number(v, f"{field}[{i}]") for i, v in enumerate(values)])
    form = (SplineGait if spline else FourierGait)(names, np.array(rows), period)
    joint_rows = [name for name in names if name != TILT_OSCILLATION]
    problem = angle_rows_problem(form.select(joint_rows))
    if problem:
        fail(f"reference.{problem.split(':')[0]}", None, problem.split(": ", 1)[1])
    if TILT_OSCILLATION in names:
        tilt = (
            tilt_target
            + form.select([TILT_OSCILLATION]).sample(
                np.linspace(0, period, SERIES_SAMPLES, endpoint=False)
            )[0]
        )
        low, high = TILT_LIMITS
        if tilt.min() <= low or tilt.max() >= high:
            fail(
                f"reference.{TILT_OSCILLATION}",
                None,
                "the tilt reference tilt_target + "
                f"{TILT_OSCILLATION} reaches {np.rad2deg(tilt.min()):.3g} to "
                f"{np.rad2deg(tilt.max()):.3g} deg, outside the fall limits "
                f"({np.rad2deg(low):g}, {np.rad2deg(high):g}) deg",
            )
    return form


def _initial_state_section(table, fail, number) -> dict | None:
    """[initial_state]: tables ``q`` and ``qd`` of coordinate = value (rad, m; per s), and
    optionally the ``ground`` the state stands on (a ground specification, default level:
    :mod:`.ground`) and the ``subject`` it was made for (``height=M,mass=KG``, default the
    shipped model's: :mod:`~biogait.anthropometry`)."""
    from ..anthropometry import SubjectError, parse_subject
    from .ground import GroundError, parse_ground

    if table is None:
        return None
    state = {}
    for key in table if isinstance(table, dict) else ():
        if key not in ("q", "qd", "ground", "subject"):
            fail(f"initial_state.{key}", None, "unknown field (fields: q, qd, ground, subject)")
    for key, parse, error in (
        ("ground", parse_ground, GroundError),
        ("subject", parse_subject, SubjectError),
    ):
        if isinstance(table, dict) and key in table:
            try:
                state[key] = parse(str(table[key])).spec
            except error as err:
                fail(f"initial_state.{key}", table[key], str(err))
    for key in ("q", "qd"):
        entries = table.get(key) if isinstance(table, dict) else None
        if not isinstance(entries, dict):
            fail(f"initial_state.{key}", entries, "missing table of coordinate = value")
        state[key] = {name: number(v, f"initial_state.{key}.{name}") for name, v in entries.items()}
    return state


def write_controller(path: Path, params: ControllerParameters, comments: list[str]):
    """Write a controller file that :func:`load_controller` reads back (gains and BDCs
    clipped into their bounds against solver round-off), via a temporary name."""
    joints = params.joints

    def numbers(values):
        return "[" + ", ".join(repr(float(v)) for v in values) + "]"

    def by_joint(values):
        return (
            "{ " + ", ".join(f"{joint} = {float(v)!r}" for joint, v in zip(joints, values)) + " }"
        )

    def gains(values):
        return np.clip(values, *GAIN_BOUNDS)

    lines = (
        [signature_line()]
        + [f"# {c}".rstrip() for c in comments]
        + [
            "",
            "[gains]",
            f"kp = {by_joint(gains(params.kp))}   # Lambda_p^a (1/s^2)",
            f"kd = {by_joint(gains(params.kd))}   # Lambda_d^a (1/s)",
            f"kp_tilt = {float(gains(params.kp_tilt))!r}",
            f"kd_tilt = {float(gains(params.kd_tilt))!r}",
            f"tilt_target = {float(params.tilt_target)!r}   # rad",
            "",
            "[bdc]",
        ]
    )
    for j, phase in enumerate(PHASES):
        column = np.clip(params.bdc[:, j], 0, 1)
        entries = [f"{joint} = {float(v)!r}" for joint, v in zip(joints, column) if v > 0]
        lines.append(f"{phase} = {{ {', '.join(entries)} }}")
    if params.reference is not None:
        ref = params.reference.controller_rows(joints)
        names = list(joints) + ([TILT_OSCILLATION] if ref.coefficients[-1].any() else [])
        spline = isinstance(params.reference, SplineGait)
        what = (
            f"the control points of a periodic cubic B-spline on {ref.coefficients.shape[1]}"
            " knots per joint (rad)"
            if spline
            else "a0, a1..aK, b1..bK per joint (rad)"
        )
        lines += [
            "",
            f"# the controller's reference: {what}"
            + (
                f"; {TILT_OSCILLATION}: the tilt reference about tilt_target"
                if len(names) > len(joints)
                else ""
            ),
            "[reference]",
            f"period = {ref.period!r}",
        ]
        if spline:
            lines.append(f"form = {SPLINE_FORM!r}")
        lines += [f"{name} = {numbers(row)}" for name, row in zip(names, ref.coefficients)]
    if params.initial_state is not None:
        lines += ["", "[initial_state]"]
        if params.initial_state.get("ground", "level") != "level":
            lines.append(f"ground = {params.initial_state['ground']!r}   # it stands on")
        if "subject" in params.initial_state:
            lines.append(f"subject = {params.initial_state['subject']!r}   # it was made for")
        for key in ("q", "qd"):
            entries = ", ".join(
                f"{name} = {float(v)!r}" for name, v in params.initial_state[key].items()
            )
            lines.append(f"{key} = {{ {entries} }}")
    write_text_atomically(Path(path), "\n".join(lines) + "\n")
