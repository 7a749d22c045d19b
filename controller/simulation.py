"""Closed-loop forward simulation: generated model + contact + the controller, compiled.

State x = (q, q̇) (rad, m; rad/s, m/s). Every point with a radius is a contact sphere,
meeting the ground by the model's contact law (:mod:`biogait.contact`); the model's
``push`` point takes a horizontal force. The controller runs in one of
:data:`CONTROLLER_MODES` (:mod:`.modes`, a module each):

* ``held`` (:mod:`.modes.held`): updated every ``control_period`` (1 ms, as the paper),
  torques held between updates, the contact forces it measures those at the update
  instant; the plant is integrated by the linearly implicit Rodas3 method
  (:mod:`.rosenbrock`), L-stable against the stiff contact, one step per period by
  default; or
* ``continuous`` (:mod:`.modes.continuous`): evaluated at every stage of classical RK4 (the
  mode the collocation agrees with).

One control period is one CasADi function, generated to C and compiled once (cached by
hash), with a C driver that calls it once per update and stops at the first update that
starts from a fall (:mod:`.update_loop`), so the loop runs without Python; Python sums the
reference for a chunk of ``updates_per_chunk`` updates and keeps the records. A later
process finds the compiled loop by a fingerprint of what it is built from (this package's
source, the generated model, the settings) and skips building its expression graph.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from pathlib import Path

import casadi as ca
import numpy as np

from .. import clib
from ..contact import SphereContact, model_contact
from ..model import GeneratedModel
from .batch_loop import LANES, BatchLoop
from .control_law import control_law, reference_rows
from .defaults import PUSH_DURATION, PUSH_START, SINKAGE, START_SPEED
from .ground import LEVEL, GroundModel
from .limits import MIN_PELVIS_HEIGHT, TILT_LIMITS, start_value_problem
from .modes import CONTROLLER_MODES, PeriodInputs
from .parameters import ParameterLayout
from .reference import CONSISTENT_REFERENCE, Reference, model_gait
from .update_loop import UpdateLoop

CONTROL_PERIOD = 1e-3  # s, the paper's controller update (1 kHz): held mode's period

MODES = tuple(CONTROLLER_MODES)
DEFAULT_STEPS = {name: mode.default_step for name, mode in CONTROLLER_MODES.items()}
INTEGRATORS = {name: mode.integrator for name, mode in CONTROLLER_MODES.items()}


@dataclass(frozen=True)
class Push:
    """Horizontal force (N, + forward) on the model's push point from ``start`` for
    ``duration`` seconds."""

    force: float = 0.0
    start: float = PUSH_START
    duration: float = PUSH_DURATION


NO_PUSH = Push()  # the unpushed run's (zero) push


def sphere_contacts(
    model: GeneratedModel, q, qd, p, ground: GroundModel = LEVEL
) -> dict[int, SphereContact]:
    """The model's contact law at every contact sphere against ``ground``, by model point
    index."""
    law, constants = model_contact(model.manifest)
    pos, vel, _, omega = model["points"](q, qd, p)
    return {
        i: law.sphere(
            pos[:, i],
            vel[:, i],
            omega[i],
            p[model.parameter_names.index(f"{model.point_names[i]}.radius")],
            constants,
            ground,
        )
        for i in model.sphere_indices
    }


def point_wrenches(
    model: GeneratedModel,
    q,
    qd,
    p,
    push_force,
    ground: GroundModel = LEVEL,
    contacts: dict[int, SphereContact] | None = None,
):
    """Wrenches (fx, fy, mz) on every model point, stacked (3k): contact forces on the
    spheres against ``ground`` (``contacts``, if the caller has them), the push on the push
    point, zero elsewhere."""
    contacts = sphere_contacts(model, q, qd, p, ground) if contacts is None else contacts
    wrenches = []
    for i in range(len(model.point_names)):
        if i in contacts:
            wrenches += list(contacts[i].wrench)
        elif i == model.push_index:
            wrenches += [push_force, 0, 0]
        else:
            wrenches += [0, 0, 0]
    return ca.vertcat(*wrenches)


def closed_loop_expressions(
    model: GeneratedModel, x, c, reference, p, push_force, ground: GroundModel = LEVEL
):
    """(ẋ, τ, f, P_u, phase weights) of the closed loop as expressions in symbols of the
    caller: x = (q, q̇); c the controller vector; ``reference`` stacks q_ref, q̇_ref, q̈_ref
    of the controller's rows (the actuated joints, then θ̃, or the joints alone); p the
    model parameters; ``push_force`` (N, + forward) on the push point; the feet on
    ``ground`` (:mod:`.ground`). The one place the
    plant, contact and control law are put together.

    The plant is the controller's own model, so ẋ is the reduced closed loop: q̈_a = P and
    the base rows q̈_u = −M_uu⁻¹ (M_ua P + g_u), identical to the forward dynamics under the
    computed τ (a test compares them) but without the full mass matrix's factorization."""
    n = model.n_coordinates
    q, qd = x[:n], x[n:]
    f = point_wrenches(model, q, qd, p, push_force, ground)
    law = control_law(model, q, qd, f, reference, c, p)
    qdd = [None] * n
    for row, i in enumerate(model.actuated_index):
        qdd[i] = law.P[row]
    for row, i in enumerate(model.unactuated_index):
        qdd[i] = law.base_acceleration[row]
    rate = ca.vertcat(qd, *qdd)
    return rate, law.tau, f, law.P_u, law.weights


def reference_samples(reference, times):
    """The controller rows' samples of a reference at many known times (s): values, first
    and second time derivatives stacked (3·rows × len(times)). ``reference`` is a
    :class:`~.reference.Reference` (numbers), or a pair (coefficients, reference) whose
    coefficients are symbolic (an MX expression of them: the reference's basis is known)."""
    if isinstance(reference, tuple):
        coefficients, form = reference
        return ca.vertcat(
            *[ca.mtimes(coefficients, ca.DM(b)) for b in form.basis(np.asarray(times, dtype=float))]
        )
    return reference.samples(times)


def closed_loop_functions(
    model: GeneratedModel, ground: GroundModel = LEVEL
) -> dict[str, ca.Function]:
    """The closed loop's SX functions, built once from :func:`closed_loop_expressions`.

    * ``rate_held(x, t, tau, p, push) → ẋ``: the plant under given joint torques;
    * ``rate_sampled(x, t, c, reference, p, push) → ẋ``: the plant under the control law;
    * ``update_sampled(x, t, c, reference, p, push) → (ẋ, tau, f, P_u, phase)``: both at a
      control update, sharing every subexpression (ẋ there is the same in both modes: the
      torques held from t are those computed at t).

    x = (q, q̇); c the controller vector; ``reference`` the reference's samples at t (3·rows:
    values, first and second derivatives of the controller's rows,
    :meth:`~.reference.Reference.samples`), so that any form of reference is summed once per
    time outside, not at every stage in C; p the model parameters; push = (force N, start
    s, stop s) on the push point; the feet on ``ground``."""
    n, n_a = model.n_coordinates, len(model.actuated)
    x, t = ca.SX.sym("x", 2 * n), ca.SX.sym("t")
    c, p = ca.SX.sym("c", ParameterLayout(n_a).size), ca.SX.sym("p", len(model.parameter_names))
    sample = ca.SX.sym("reference", 3 * reference_rows(n_a))
    push = ca.SX.sym("push", 3)
    tau_in = ca.SX.sym("tau", n_a)
    q, qd = x[:n], x[n:]
    push_force = push[0] * (t >= push[1]) * (t < push[2])
    rate, tau, f, P_u, weights = closed_loop_expressions(model, x, c, sample, p, push_force, ground)
    sampled = [x, t, c, sample, p, push]
    return {
        "rate_held": ca.Function(
            "rate_held",
            [x, t, tau_in, p, push],
            [ca.vertcat(qd, model["forward_dynamics"](q, qd, tau_in, f, p))],
            {"cse": True},
        ),
        "rate_sampled": ca.Function("rate_sampled", sampled, [rate], {"cse": True}),
        "update_sampled": ca.Function(
            "update_sampled", sampled, [rate, tau, f, P_u, weights], {"cse": True}
        ),
    }


def sample_offsets(mode: str, step: float, substeps: int) -> np.ndarray:
    """The times (s, from the update's t) at which one control period of ``mode`` reads
    the reference (the mode's own: the update alone when held, every RK4 stage's time when
    continuous)."""
    return CONTROLLER_MODES[mode].offsets(step, substeps)


def sample_times(update_times, mode: str, step: float, substeps: int) -> np.ndarray:
    """Every time (s) at which control periods starting at ``update_times`` read the
    reference, period after period (:func:`sample_offsets` of each): the columns of the
    samples :func:`control_update` takes, one period's after another's."""
    return (
        np.asarray(update_times, dtype=float)[:, None] + sample_offsets(mode, step, substeps)
    ).ravel()


def control_update(
    model: GeneratedModel, mode: str, step: float, substeps: int, ground: GroundModel = LEVEL
) -> ca.Function:
    """One control period of the closed loop, ``substeps`` steps of ``step`` s, as an MX
    function (calling the SX functions of :func:`closed_loop_functions`):
    (x, t, c, samples, p, push) ↦ (x at t + substeps·step, τ, f, P_u, phase weights at t),
    ``samples`` the reference at t + :func:`sample_offsets` (3·rows × that many;
    :func:`reference_samples`); the state at the period's end is ``mode``'s
    (:data:`CONTROLLER_MODES`: Rodas3 under held torques, or RK4 of the control law). The
    feet on ``ground``."""
    n, n_a = model.n_coordinates, len(model.actuated)
    functions = closed_loop_functions(model, ground)
    X, T = ca.MX.sym("x", 2 * n), ca.MX.sym("t")
    C = ca.MX.sym("c", ParameterLayout(n_a).size)
    S = ca.MX.sym("samples", 3 * reference_rows(n_a), len(sample_offsets(mode, step, substeps)))
    P, PUSH = ca.MX.sym("p", len(model.parameter_names)), ca.MX.sym("push", 3)
    rate_now, tau_now, f_now, pu_now, w_now = functions["update_sampled"](X, T, C, S[:, 0], P, PUSH)
    state = CONTROLLER_MODES[mode].period(
        PeriodInputs(
            model,
            functions,
            partial(point_wrenches, model, ground=ground),
            step,
            substeps,
            X,
            T,
            C,
            S,
            P,
            PUSH,
            rate_now,
            tau_now,
        )
    )
    return ca.Function(
        "control_period", [X, T, C, S, P, PUSH], [state, tau_now, f_now, pu_now, w_now]
    )


class ClosedLoop:
    """The compiled closed loop for one model, controller mode, integrator setting and ground
    (:mod:`.ground`); any reference (:class:`~.reference.Reference`) runs on it."""

    def __init__(
        self,
        model: GeneratedModel,
        step: float | None = None,
        control_period: float = CONTROL_PERIOD,
        mode: str = "held",
        updates_per_chunk: int = 1000,
        ground: GroundModel = LEVEL,
    ):
        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, not {mode!r}")
        step = DEFAULT_STEPS[mode] if step is None else step
        substeps = round(control_period / step)
        if substeps < 1 or abs(substeps * step - control_period) > 1e-12:
            raise ValueError(
                f"control period {control_period} s is not a multiple of the step {step} s"
            )
        self.model, self.mode, self.ground = model, mode, ground
        self.step, self.control_period, self.substeps = step, control_period, substeps
        self.updates_per_chunk = updates_per_chunk
        self.n_controller = ParameterLayout(len(model.actuated)).size
        # the reference's sample times in a chunk, from its first update (s)
        self._chunk_grid = sample_times(
            control_period * np.arange(updates_per_chunk), mode, step, substeps
        )

        self._one_period = partial(control_update, model, mode, step, substeps, ground)
        self._fingerprint = clib.source_fingerprint(
            [Path(__file__).parent], model, mode, step, substeps, ground
        )
        self._fall = (model.tilt_index, model.height_index, *TILT_LIMITS, MIN_PELVIS_HEIGHT)
        self._loop = UpdateLoop(self._one_period, f"biogait_loop_{mode}", self._fingerprint)
        self._batch = None  # the batch loop (run_batch), compiled on first use

    def run(
        self,
        x0,
        duration: float,
        c,
        reference: Reference,
        p,
        push: Push = NO_PUSH,
        progress=None,
        start_time: float = 0.0,
    ):
        """Simulate from x0 at ``start_time`` (s; the reference and the push see absolute
        time) for ``duration`` s or until a fall, the controller tracking ``reference`` (its
        controller rows). Returns a dict of arrays sampled at every control update (t, x,
        tau, f, P_u, phase) and the fall time (None if it walked). ``progress(t,
        duration)`` is called after every chunk of ``updates_per_chunk`` updates if
        given."""
        record = _Record(x0)
        push_vector = _push_vector(push)
        for times, samples in self._chunks(reference, duration, start_time, progress):
            if record.fall_time is not None:
                break
            record.add(times, *self._loop(record.x, times, c, samples, p, push_vector, self._fall))
        return record.result()

    def run_batch(
        self,
        x0s,
        duration: float,
        cs,
        reference,
        p,
        pushes,
        start_time: float = 0.0,
    ) -> list[dict]:
        r""":meth:`run` for many runs in lockstep, :data:`~.batch_loop.LANES` at a time in
        one compiled loop (:mod:`.batch_loop`): start states ``x0s``, controller vectors
        ``cs``, references and :class:`Push`\ es ``pushes``, one per run (a single c or
        :class:`~.reference.Reference` is every run's); the parameters and time shared.
        Returns :meth:`run`'s dict for each run, in order, equal to its single run's to
        round-off."""
        if len(x0s) == 0:
            return []
        x0s = np.atleast_2d(np.asarray(x0s, dtype=float))
        cs = np.broadcast_to(np.asarray(cs, dtype=float), (len(x0s), self.n_controller))
        references = [reference] * len(x0s) if isinstance(reference, Reference) else reference
        if not len(pushes) == len(references) == len(x0s):
            raise ValueError(
                f"{len(x0s)} start states but {len(references)} references and {len(pushes)} pushes"
            )
        records = []
        for first in range(0, len(x0s), LANES):
            group = range(first, min(first + LANES, len(x0s)))
            records += self._run_group(
                [_Record(x0s[i]) for i in group],
                duration,
                cs[group.start : group.stop],
                [references[i] for i in group],
                p,
                [_push_vector(pushes[i]) for i in group],
                start_time,
            )
        return [record.result() for record in records]

    def _run_group(self, records, duration, cs, references, p, pushes, start_time):
        """Up to LANES runs through the batch loop, chunk by chunk, each chunk's runs those
        still walking."""
        if self._batch is None:
            self._batch = BatchLoop(
                self._one_period, f"biogait_batch_{self.mode}", self._fingerprint
            )
        distinct = {id(r): self._chunks(r, duration, start_time) for r in references}
        for chunk in zip(*distinct.values()):
            by_reference = dict(zip(distinct, chunk))
            times = chunk[0][0]
            walking = [i for i, r in enumerate(records) if r.fall_time is None]
            if not walking:
                break
            outcomes = self._batch(
                [records[i].x for i in walking],
                times,
                cs[walking],
                [by_reference[id(references[i])][1] for i in walking],
                p,
                [pushes[i] for i in walking],
                self._fall,
            )
            for i, (done, outputs) in zip(walking, outcomes):
                records[i].add(times, done, outputs)
        return records

    def _chunks(self, reference: Reference, duration: float, start_time: float, progress=None):
        """(update times, the reference's samples for them) of every chunk of up to
        ``updates_per_chunk`` updates from ``start_time`` for ``duration`` s, ``progress``
        called after each."""
        sampler = reference.controller_rows(self.model.actuated).sampler(self._chunk_grid)
        samples_per_update = len(sample_offsets(self.mode, self.step, self.substeps))
        t0, end = start_time, start_time + duration
        while t0 < end - 1e-12:
            count = min(
                self.updates_per_chunk, int(np.ceil((end - t0) / self.control_period - 1e-9))
            )
            yield (
                t0 + self.control_period * np.arange(count),
                sampler(t0)[:, : count * samples_per_update],
            )
            t0 += count * self.control_period
            if progress is not None:
                progress(min(t0, end) - start_time, duration)


def _push_vector(push: Push) -> list[float]:
    """The compiled loop's push: (force N, start s, stop s)."""
    return [push.force, push.start, push.start + push.duration]


class _Record:
    """One run's records, chunk by chunk (:meth:`ClosedLoop.run`'s dict)."""

    def __init__(self, x0):
        self.x = np.asarray(x0, dtype=float)
        self.fall_time = None
        self._chunks = {"t": [], "x": [], "tau": [], "f": [], "P_u": [], "phase": []}

    def add(self, times, done: int, outputs) -> None:
        """A chunk's outcome: ``done`` of its updates at ``times`` before a fall, and the
        loop's outputs of those (states after each update, τ, f, P_u, phase)."""
        xs, tau, f, pu, w = outputs
        if done < len(times):
            self.fall_time = float(times[done])
        starts = np.hstack([self.x[:, None], xs[:, : done - 1]]) if done else xs
        for key, value in (("x", starts), ("tau", tau), ("f", f), ("P_u", pu), ("phase", w)):
            self._chunks[key].append(value.copy())
        self._chunks["t"].append(times[:done])
        if done:
            self.x = xs[:, -1].copy()

    def result(self) -> dict:
        result = {key: _joined(chunks) for key, chunks in self._chunks.items()}
        result["fall_time"] = self.fall_time
        return result


def _joined(chunks: list[np.ndarray]) -> np.ndarray:
    """A record's chunks one after another along the last axis (one chunk: itself, a copy
    already)."""
    if len(chunks) == 1:
        return chunks[0]
    return np.concatenate(chunks, axis=-1) if chunks else np.zeros((0,))


def initial_state(
    model: GeneratedModel, reference: Reference, tilt: float, forward_speed: float, sinkage: float
) -> np.ndarray:
    """A state consistent with the geometry at t = 0 for a reference of the joints only (the
    data): joints on the reference, the given pelvis tilt (rad) and forward speed (m/s), and
    the pelvis height that puts the lowest contact sphere ``sinkage`` m into level ground,
    its vertical speed zero."""
    n = model.n_coordinates
    q, qd = np.zeros(n), np.zeros(n)
    angle, velocity, _ = reference.select(model.actuated).evaluate(0.0)
    q[model.actuated_index], qd[model.actuated_index] = angle, velocity
    tilt_i, x_i, y_i = model.tilt_index, model.forward_index, model.height_index
    q[tilt_i], qd[x_i] = tilt, forward_speed
    lowest, pos, vel, bottoms = _lowest_sphere(model, q, qd)
    q[y_i] = -sinkage - bottoms[lowest]
    qd[y_i] = -vel[1, lowest]
    return np.concatenate([q, qd])


def _lowest_sphere(model: GeneratedModel, q, qd):
    """The index of the contact sphere lowest at (q, q̇), and every point's position and
    velocity (2 × points) and bottom height (m; NaN for points that are not spheres)."""
    pos, vel, _, _ = (np.array(v) for v in model["points"](q, qd, model.default_parameters))
    bottoms = pos[1] - model.point_radii
    return int(np.nanargmin(bottoms)), pos, vel, bottoms


def settle(model: GeneratedModel, x0, sinkage: float) -> np.ndarray:
    """x0 with the pelvis raised or lowered so that its lowest contact sphere is ``sinkage``
    m into level ground, the speeds kept: a state made for one subject as a start for
    another (:mod:`~biogait.anthropometry`)."""
    x = np.array(x0, dtype=float)
    n = model.n_coordinates
    lowest, _, _, bottoms = _lowest_sphere(model, x[:n], x[n:])
    x[model.height_index] += -sinkage - bottoms[lowest]
    return x


def lift_onto(
    model: GeneratedModel, x0, ground: GroundModel, made_for: GroundModel = LEVEL
) -> np.ndarray:
    """The state x0, made for the ground ``made_for``, with the pelvis raised by how much
    higher ``ground`` is than that below its lowest contact sphere, so that its feet meet
    ``ground`` as they met the other; x0 itself on the ground it was made for."""
    x = np.array(x0, dtype=float)
    n = model.n_coordinates
    lowest, pos, _, _ = _lowest_sphere(model, x[:n], x[n:])
    below = pos[0, lowest]
    x[model.height_index] += float(ground.height_at(below)) - float(made_for.height_at(below))
    return x


def for_subject(
    model: GeneratedModel, controller, start_from: str, x0, subject, sinkage: float = SINKAGE
) -> np.ndarray:
    """The start state x0 (from ``start_from``, :func:`start_state`) for ``subject`` (None:
    the shipped model's): settled ``sinkage`` m deep (:func:`settle`) unless it is the
    controller file's own state made for that subject (its [initial_state]'s
    ``subject``), then x0 itself."""
    made_for = controller.start_subject if start_from == FILE_START else None
    return x0 if made_for == subject else settle(model, x0, sinkage)


def start_ground(controller, start_from: str) -> GroundModel:
    """The ground a start state stands on: the controller file's (its [initial_state]'s
    ``ground``) for the file's own state (``start_from`` FILE_START), else level."""
    return controller.start_ground if start_from == FILE_START else LEVEL


def reference_state(model: GeneratedModel, reference: Reference, t: float = 0.0) -> np.ndarray:
    """The state (q, q̇) a reference of every coordinate (a fitted one, whose feet meet the
    ground at the contact law's sinkage) gives at time t, pelvis tx shifted to 0."""
    q, qd, _ = reference.select(model.coordinates).evaluate(t)
    q[model.forward_index] = 0.0
    return np.concatenate([q, qd])


FILE_START = "the controller file's [initial_state]"


def file_start_state(model: GeneratedModel, controller) -> np.ndarray | None:
    """The controller file's [initial_state] as x0 = (q, q̇) in the model's order (None if
    it has none), each value checked against :mod:`.limits`: a ControllerFileError names
    the first out of its range."""
    from .parameters import ControllerFileError

    x0 = controller.start_state(model.coordinates)
    if x0 is None:
        return None
    n = model.n_coordinates
    translations = (model.forward_index, model.height_index)
    for i, value in enumerate(x0):
        kind, index = ("q", i) if i < n else ("qd", i - n)
        problem = start_value_problem(
            kind, value, index not in translations, kind == "q" and index == model.height_index
        )
        if problem:
            raise ControllerFileError(
                controller.source,
                f"initial_state.{kind}.{model.coordinates[index]}",
                float(value),
                problem,
            )
    return x0


def start_state(
    model: GeneratedModel,
    controller,
    reference: Reference,
    speed: float = START_SPEED,
    sinkage: float = SINKAGE,
) -> tuple[np.ndarray, str]:
    """The state a run of ``controller`` tracking ``reference`` starts from, and where it
    came from, in words: the controller file's [initial_state] (:data:`FILE_START`), else
    the reference's own state at t = 0 (when it has a row for every coordinate), else one
    built from the geometry (:func:`initial_state`) at ``speed`` (m/s; default the
    reference implementation's) and ``sinkage`` (m)."""
    x0 = file_start_state(model, controller)
    if x0 is not None:
        return x0, FILE_START
    if reference.has(model.coordinates):
        return reference_state(model, reference), "the reference's state at t = 0"
    missing = [c for c in model.coordinates if c not in reference.coordinates]
    return (
        initial_state(model, reference, controller.tilt_target, speed, sinkage),
        f"built from the geometry at {speed:g} m/s and a sinkage of {sinkage:g} m "
        f"(the reference has no row for {', '.join(missing)})",
    )


def tracked_reference_and_start(
    model: GeneratedModel, controller
) -> tuple[Reference, np.ndarray, str]:
    """What a controller file walks by default, as ``biogait simulate`` runs it: the
    reference it tracks (its own [reference], else the shipped consistent one) and its
    :func:`start_state`, with where that came from (:data:`FILE_START`: the file's)."""
    reference = controller.reference or model_gait(model, CONSISTENT_REFERENCE)
    return (reference, *start_state(model, controller, reference))
