"""The controller problem on a fixed gait: gains, balance coefficients and θ_set chosen for
stability and pushes, once the gait is.

With the gait fixed (the exact gait of :mod:`~biogait.controller.exact_gait`), every
controller walks it in continuous mode under its own derived reference
(:class:`~biogait.controller.derived_reference.GaitBalance`): the controller no longer
shapes the nominal cycle, only what a perturbation does. A candidate is therefore judged by
simulating it from the gait's start: unpushed in both modes (how far it strays from the
gait), and under each push of :class:`Scenarios` from the unpushed run's state at the push's
onset (whether it falls, and how long it takes to recover). Survival is a property of whole
nonlinear trajectories with contact changes; the simulation sees it as the user's
``biogait simulate`` will.

Decision vector z (the order of :class:`ControllerLayout`), n_a actuated joints in the
model's order:

    z[0 : n_a]          ln Λp of each joint (Λp in 1/s²)
    z[n_a : 2 n_a]      ln Λd of each joint (1/s)
    z[2 n_a], +1        ln Λp_u, ln Λd_u (the tilt's)
    then, per phase of PHASES, the logits of the BDCs of the joints that may carry balance in
                        it (carries_balance), the first joint's logit fixed at 0 and left
                        out: Π = softmax(0, logits), so each phase's BDCs are in [0, 1] and
                        sum to 1 (the paper's bounds and sums)
    z[-1]               θ_set (rad), clipped into the fall limits (TILT_LIMITS, less
                        TILT_MARGIN), as a controller file's must be

Every decoded gain set is projected onto the held-torque bound (:func:`~.held_bound.
held_feasible`), so the paper's 1 kHz held torques stay stable with it. A candidate whose
derived reference leaves the angles a controller file may hold (±MAX_ANGLE: soft gains
turn a balance term into a correction of radians) is infeasible: it costs more than any
candidate that falls in every run, by the excess in rad.

Cost of a candidate, the sum over the modes:
- an unpushed run that falls: FALL_COST per pushed run of its mode and once more, plus the
  seconds it had left;
- otherwise FOLLOW_COST per degree by which its largest joint error from the gait over the
  whole run exceeds FOLLOWING_LIMITS[mode], and for each pushed run: a fall costs FALL_COST
  plus the seconds left to the horizon; a survived push costs its recovery beyond
  RECOVERY_LIMIT (the paper's 2 s, :func:`~biogait.controller.results.recovery_time`
  against the unpushed run's bands; no recovery: the seconds to the horizon) plus
  RECOVERY_COST per second of recovery;
- MULTIPLIER_COST per unit by which the largest Floquet multiplier of a mode exceeds
  MULTIPLIER_LIMIT, estimated from the unpushed run and its twin started PERTURBATION away
  (:func:`largest_multiplier`; None, and no cost, if either falls).
Every evaluation is a pure function of z: results do not depend on the workers.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..controller.body import peak_loads
from ..controller.defaults import PUSH_DURATION
from ..controller.derived_reference import GaitBalance, knot_count
from ..controller.exact_gait import ExactGait
from ..controller.limits import MAX_ANGLE, TILT_LIMITS, angle_peaks
from ..controller.parameters import PHASES, ControllerParameters, carries_balance
from ..controller.results import nominal_bands, recovery_time, tilt_and_speed
from ..controller.robustness import PAPER_ONSET
from ..controller.simulation import MODES, NO_PUSH, ClosedLoop, Push
from ..model import GeneratedModel
from .held_bound import held_feasible

FALL_COST = 100.0
RECOVERY_LIMIT = 2.0  # s, the paper's
RECOVERY_COST = 0.1  # per s of recovery: among survivors, the faster recovery wins
# per degree of following error beyond the limit: 0.1° over costs as much as a fall, so
# that the search does not buy a survived push with following
FOLLOW_COST = 1000.0
# deg: the largest joint error from the gait a controller may have unpushed
FOLLOWING_LIMITS = {"held": 0.3, "continuous": 0.1}
# the largest Floquet multiplier a controller may have in either mode (the target), and the
# cost per unit above it: 0.1 too far costs as much as a fall
MULTIPLIER_LIMIT = 0.7
MULTIPLIER_COST = 1000.0
PERTURBATION = 1e-6  # the perturbed twin's start: this times a fixed unit vector, tx left out
LOGIT_FLOOR = 1e-4  # the smallest BDC an encoded controller's logit represents
TILT_MARGIN = 1e-3  # rad, θ_set's distance from the fall limits at least


@dataclass(frozen=True)
class Scenarios:
    """The runs every candidate is simulated through, from the gait's start.

    Unpushed, in each of ``modes``. The continuous mode's run lasts ``drift_cycles`` gait
    cycles: its orbit is the exact gait itself, and a loop for which that orbit is unstable
    (or a phase switch moves it off) drifts from it by up to 1.5 degrees, visibly only after
    four to six cycles. The held mode settles on an orbit of its own near the gait within
    two cycles; its run lasts ``held_cycles`` (or as long as its pushes need).

    Pushed, in each of ``push_modes``: each of ``pushes`` (N, forward positive) on the trunk
    at ``onset`` s for PUSH_DURATION, and ``onset_force`` at each of ``onsets`` (s). A
    pushed run starts from the unpushed run's state before its onset and ends at a fall, at
    ``horizon_cycles`` cycles from the start, or once tilt and speed have been back inside
    the unpushed run's bands for ``settled_cycles`` cycles. One that only touches the bands
    often falls seconds later, and a loop that stayed a whole cycle inside them still left
    them again (the +150 N held run of a controller so chosen: back for good only 3.5 s
    after the push, against 1.7 s when its run ended); two cycles cost a fifth more time.

    The pushes are simulated in both modes: in lockstep a candidate's held pushes add about
    a third to its time, and a controller chosen on continuous pushes alone fell in 2 of its
    10 pushed runs with held torques where the continuous loop recovered."""

    pushes: tuple[float, ...] = (30.0, 150.0, 300.0, -30.0, -150.0, -300.0)
    onset: float = PAPER_ONSET
    onset_force: float = 150.0
    onsets: tuple[float, ...] = (1.12, 1.40, 1.68, 1.96)  # s: quarters of the second cycle
    horizon_cycles: float = 6.0
    settled_cycles: float = 2.0
    drift_cycles: float = 8.0
    held_cycles: float = 3.5
    modes: tuple[str, ...] = MODES
    push_modes: tuple[str, ...] = MODES

    @property
    def runs(self) -> list[tuple[float, float]]:
        """The pushed runs' (force N, onset s), the paper's first."""
        return [(force, self.onset) for force in self.pushes] + [
            (self.onset_force, onset) for onset in self.onsets
        ]


@dataclass(frozen=True)
class ControllerLayout:
    """The decision vector's order (module docstring) for the actuated joints of
    ``model``."""

    model: GeneratedModel

    @property
    def joints(self) -> tuple[str, ...]:
        return tuple(self.model.actuated)

    @property
    def balance_joints(self) -> list[list[int]]:
        """Per phase, the joints (indices) that may carry its balance coefficients."""
        return [
            [j for j, name in enumerate(self.joints) if carries_balance(self.model, name, phase)]
            for phase in PHASES
        ]

    @property
    def size(self) -> int:
        return 2 * len(self.joints) + 2 + sum(len(j) - 1 for j in self.balance_joints) + 1

    def encode(self, controller: ControllerParameters) -> np.ndarray:
        """z of ``controller`` (its gains projected first; BDCs floored at LOGIT_FLOOR)."""
        gains = held_feasible(
            np.r_[controller.kp, controller.kd, controller.kp_tilt, controller.kd_tilt]
        )
        z = [np.log(gains)]
        for j, joints in enumerate(self.balance_joints):
            share = np.maximum(controller.bdc[joints, j], LOGIT_FLOOR)
            z.append(np.log(share[1:] / share[0]))
        return np.concatenate([*z, [controller.tilt_target]])

    def decode(self, z: np.ndarray, template: ControllerParameters) -> ControllerParameters:
        """The controller of z: ``template`` with z's gains, BDCs and θ_set, no reference."""
        n = len(self.joints)
        gains = held_feasible(np.exp(z[: 2 * n + 2]))
        bdc, at = np.zeros((n, len(PHASES))), 2 * n + 2
        for j, joints in enumerate(self.balance_joints):
            logits = np.r_[0.0, z[at : at + len(joints) - 1]]
            at += len(joints) - 1
            weights = np.exp(logits - logits.max())
            bdc[joints, j] = weights / weights.sum()
        tilt = float(np.clip(z[at], TILT_LIMITS[0] + TILT_MARGIN, TILT_LIMITS[1] - TILT_MARGIN))
        return replace(
            template,
            kp=gains[:n],
            kd=gains[n : 2 * n],
            kp_tilt=float(gains[2 * n]),
            kd_tilt=float(gains[2 * n + 1]),
            bdc=bdc,
            tilt_target=tilt,
            reference=None,
        )


@dataclass
class ControllerProblem:
    """The controller problem on ``gait`` (module docstring): ``template`` gives what z
    does not (the joints, the source), ``scenarios`` the runs. The loops and the gait's
    balance samples are built on first use, in each process that evaluates."""

    gait: ExactGait
    template: ControllerParameters
    scenarios: Scenarios = Scenarios()
    _built: dict = field(default_factory=dict, repr=False, compare=False)

    def __getstate__(self):  # a worker builds its own loops
        return {**self.__dict__, "_built": {}}

    @property
    def run_count(self) -> int:
        """The runs a candidate is simulated through, unpushed and pushed, over the modes."""
        s = self.scenarios
        return sum(1 + (len(s.runs) if mode in s.push_modes else 0) for mode in s.modes)

    @property
    def layout(self) -> ControllerLayout:
        return ControllerLayout(self.gait.model)

    def _parts(self) -> dict:
        if not self._built:
            model, gait = self.gait.model, self.gait
            self._built.update(
                balance=GaitBalance(
                    model, gait.knot_states(knot_count(gait.period)), gait.period, gait.ground
                ),
                loops={
                    mode: ClosedLoop(model, mode=mode, ground=gait.ground)
                    for mode in self.scenarios.modes
                },
            )
        return self._built

    def controller(self, z: np.ndarray) -> ControllerParameters:
        """The controller of z with the reference under which it walks the gait."""
        controller = self.layout.decode(np.asarray(z, dtype=float), self.template)
        return replace(controller, reference=self._parts()["balance"].reference(controller))

    def evaluate(self, z: np.ndarray) -> dict:
        """z's cost (module docstring) and what went into it: per mode, the unpushed run's
        fall time, largest following error (deg), peak vertical force of a foot (BW) and
        joint moment (N m/kg) and largest Floquet multiplier (estimated; None after a
        fall), and each push's fall time and recovery time (s; None: it did not recover in
        the run) and peak loads."""
        return self.evaluate_many([z])[0]

    def evaluate_many(self, zs) -> list[dict]:
        """:meth:`evaluate` of each of ``zs``, their runs in lockstep (:meth:`ClosedLoop.
        run_batch`, each with its own controller and reference): the unpushed runs of all
        candidates together, and their pushes of one onset together."""
        controllers = [self.controller(z) for z in zs]
        results: list = [None] * len(controllers)
        feasible = []
        for i, controller in enumerate(controllers):
            excess = float(angle_peaks(controller.reference).max() - MAX_ANGLE)
            if excess > 0:
                results[i] = {
                    "cost": FALL_COST * (self.run_count + 1) + excess,
                    "modes": {},
                    "infeasible": f"its derived reference reaches {MAX_ANGLE + excess:.4g} rad",
                    "runs": self.run_count,
                }
            else:
                feasible.append(i)
        modes = {i: {} for i in feasible}
        for mode in self.scenarios.modes:
            runs = self._nominal_runs(mode, [controllers[i] for i in feasible])
            for i, (nominal, twin) in zip(feasible, runs):
                modes[i][mode] = self._unpushed_outcome(mode, nominal, twin)
            if mode in self.scenarios.push_modes:
                self._add_pushes(
                    mode,
                    [
                        (modes[i][mode], controllers[i], nominal)
                        for i, (nominal, _) in zip(feasible, runs)
                        if nominal["fall_time"] is None
                    ],
                )
        for i in feasible:
            cost = float(sum(m["cost"] for m in modes[i].values()))
            results[i] = {"cost": cost, "modes": modes[i]}
        return results

    def _run_length(self, mode: str) -> float:
        """s: the unpushed run of ``mode``, as long as its pushes need (:class:`Scenarios`)."""
        gait, s = self.gait, self.scenarios
        cycles = s.drift_cycles if mode == "continuous" else s.held_cycles
        horizon = s.horizon_cycles * gait.period
        return max(cycles * gait.period, horizon if mode in s.push_modes else 0.0)

    def _nominal_runs(
        self, mode: str, controllers: list[ControllerParameters]
    ) -> list[tuple[dict, dict]]:
        """The unpushed run of each of ``controllers`` in ``mode`` from the gait's start, and
        its twin from the start perturbed by PERTURBATION (:func:`largest_multiplier`)."""
        loop, start = self._parts()["loops"][mode], self.gait.start
        twin_start = start + PERTURBATION * perturbation_direction(self.gait.model)
        n = len(controllers)
        cs = [controller.vector() for controller in controllers] * 2
        references = [controller.reference for controller in controllers] * 2
        p, length = self.gait.model.default_parameters, self._run_length(mode)
        # in lockstep even alone: a run's lane is the same whatever runs beside it, so an
        # outcome does not depend on how a generation is shared among the workers
        runs = loop.run_batch(
            [start] * n + [twin_start] * n, length, cs, references, p, [NO_PUSH] * (2 * n)
        )
        return list(zip(runs[:n], runs[n:]))

    def _unpushed_outcome(self, mode: str, nominal: dict, twin: dict) -> dict:
        """A mode's outcome from its unpushed run and twin: the cost of a fall, or of the
        following error and the multiplier, with what went into it (the pushes to come:
        :meth:`_add_pushes`)."""
        gait, s = self.gait, self.scenarios
        model = gait.model
        pushed = len(s.runs) if mode in s.push_modes else 0
        loads = peak_loads(model, nominal)
        outcome = {
            "cost": 0.0,
            "fall_time": nominal["fall_time"],
            "following_deg": None,
            "peak_grf_bw": loads[0],
            "peak_moment_nm_per_kg": loads[1],
            "largest_multiplier": None,
            "pushes": [],
            "runs": pushed + 1,
        }
        if nominal["fall_time"] is not None:
            outcome["cost"] = (
                FALL_COST * (pushed + 1) + self._run_length(mode) - nominal["fall_time"]
            )
            return outcome
        a = model.actuated_index
        following = float(np.rad2deg(np.abs(nominal["x"][a] - gait.at(nominal["t"])[a]).max()))
        multiplier = largest_multiplier(model, nominal, twin, gait.period)
        outcome["cost"] = FOLLOW_COST * max(0.0, following - FOLLOWING_LIMITS[mode])
        if multiplier is not None:
            outcome["cost"] += MULTIPLIER_COST * max(0.0, multiplier - MULTIPLIER_LIMIT)
        outcome.update(following_deg=following, largest_multiplier=multiplier)
        return outcome

    def _add_pushes(self, mode: str, walkers: list[tuple[dict, ControllerParameters, dict]]):
        """Each pushed run of :class:`Scenarios` for each (outcome, controller, unpushed run)
        of ``walkers``, its cost added to the outcome and its figures to the outcome's
        pushes."""
        gait, s = self.gait, self.scenarios
        horizon = s.horizon_cycles * gait.period
        members = []
        for _, controller, nominal in walkers:
            bands = nominal_bands(gait.model, nominal, gait.period)
            members += [
                (Push(force, onset, PUSH_DURATION), controller, nominal, bands)
                for force, onset in s.runs
            ]
        results = self._pushed_runs(self._parts()["loops"][mode], members, horizon)
        for at, (outcome, _, _) in enumerate(walkers):
            its_runs = zip(s.runs, results[at * len(s.runs) : (at + 1) * len(s.runs)])
            for (force, onset), (fall, recovery, grf, moment) in its_runs:
                if fall is not None:
                    outcome["cost"] += FALL_COST + horizon - fall
                else:
                    taken = horizon - onset - PUSH_DURATION if recovery is None else recovery
                    outcome["cost"] += max(0.0, taken - RECOVERY_LIMIT) + RECOVERY_COST * taken
                outcome["pushes"].append(
                    {
                        "force": force,
                        "onset": onset,
                        "fall_time": fall,
                        "recovery_time": recovery,
                        "peak_grf_bw": grf,
                        "peak_moment_nm_per_kg": moment,
                    }
                )
            outcome["cost"] = float(outcome["cost"])

    def _pushed_runs(self, loop: ClosedLoop, members: list[tuple], horizon: float) -> list[tuple]:
        """(fall time, recovery time, peak vertical force of a foot, peak joint moment) of
        each (push, controller, unpushed run, its bands) of ``members`` (s, None: no fall,
        no recovery; BW; N m/kg, from the onset), from the unpushed run's update before the
        push's onset (the same run as one from the gait's start, to rounding: in continuous
        mode the last RK4 step before the onset already sees the push at its last stage),
        in segments of half a cycle until the end rule of :class:`Scenarios`. Members whose
        pushes have one onset and duration share their segments, and run in lockstep
        (:meth:`ClosedLoop.run_batch`, whose lanes do not depend on what runs beside
        them)."""
        results = [None] * len(members)
        groups: dict = {}
        for i, (push, *_) in enumerate(members):
            groups.setdefault((push.start, push.duration), []).append(i)
        for indices in groups.values():
            group = self._pushed_group(loop, [members[i] for i in indices], horizon)
            for i, result in zip(indices, group):
                results[i] = result
        return results

    def _pushed_group(self, loop, members, horizon) -> list[tuple]:
        """:meth:`_pushed_runs` for members whose pushes have one onset and duration (their
        unpushed runs on one time grid, from the gait's start)."""
        model, period = self.gait.model, self.gait.period
        push = members[0][0]
        onset, end = push.start, push.start + push.duration
        grid = members[0][2]["t"]
        k = int(np.searchsorted(grid, onset - 1e-9)) - 1
        t = float(grid[k])
        states = {i: nominal["x"][:, k] for i, (_, _, nominal, _) in enumerate(members)}
        times = {i: [] for i in states}
        signals = {i: [] for i in states}
        loads = {i: (0.0, 0.0) for i in states}
        results = [None] * len(members)
        p = model.default_parameters
        settled = self.scenarios.settled_cycles * period
        stop = min(end + period, horizon)
        while states:
            live = list(states)
            runs = loop.run_batch(
                [states[i] for i in live],
                stop - t,
                [members[i][1].vector() for i in live],
                [members[i][1].reference for i in live],
                p,
                [members[i][0] for i in live],
                start_time=t,
            )
            for i, run in zip(live, runs):
                loads[i] = tuple(np.maximum(loads[i], peak_loads(model, run)))
                if run["fall_time"] is not None:
                    results[i] = (run["fall_time"], None, *loads[i])
                    del states[i]
                    continue
                next_start = float(run["t"][-1])  # the same for every run that walked
                # the last update's start is the next segment's first
                times[i].append(run["t"][:-1])
                signals[i].append(np.vstack(tilt_and_speed(model, run["x"][:, :-1])))
                states[i] = run["x"][:, -1]
                so_far = np.concatenate(times[i])
                recovery = recovery_time(so_far, np.hstack(signals[i]), members[i][3], end)
                recovered = recovery is not None and so_far[-1] - end - recovery >= settled
                if recovered or stop >= horizon - 1e-9:
                    results[i] = (None, recovery, *loads[i])
                    del states[i]
            if states:  # each of them walked this segment
                t, stop = next_start, min(stop + period / 2, horizon)
        return results


def perturbation_direction(model: GeneratedModel) -> np.ndarray:
    """A fixed unit vector over the state with no pelvis tx (a neutral direction): the
    perturbed twin's, generic enough to excite every mode of the one-cycle map."""
    direction = np.random.default_rng(0).normal(size=2 * model.n_coordinates)
    direction[model.forward_index] = 0.0
    return direction / np.linalg.norm(direction)


def largest_multiplier(model: GeneratedModel, run: dict, twin: dict, period: float):
    """An estimate of the largest Floquet multiplier's modulus from a run and its twin
    started a small perturbation away: how much their distance (pelvis tx left out) shrank
    per cycle over the last two whole cycles of the run, the power iteration of the
    one-cycle map (:mod:`~biogait.controller.stability`, which computes them exactly). In
    effect a lower bound: a mode the twin's fixed direction excites weakly has not yet
    emerged after a few cycles (the shipped robust controller: 0.19 held against 0.36).
    None if either fell or the run has fewer than three cycles."""
    if run["fall_time"] is not None or twin["fall_time"] is not None:
        return None
    cycles = int(np.floor(run["t"][-1] / period + 1e-9))
    if cycles < 3:
        return None
    keep = np.ones(run["x"].shape[0], dtype=bool)
    keep[model.forward_index] = False
    columns = np.searchsorted(run["t"], [(cycles - 2) * period - 1e-9, cycles * period - 1e-9])
    distance = [
        np.linalg.norm(run["x"][keep, k] - twin["x"][keep, k])
        for k in np.minimum(columns, run["t"].size - 1)
    ]
    return float(np.sqrt(distance[1] / distance[0]))


def falls(evaluation: dict) -> int:
    """Runs that fell over the modes of an evaluation (a mode whose unpushed run fell: all
    of its runs, the pushes not simulated; an infeasible candidate: every run)."""
    if "infeasible" in evaluation:
        return evaluation["runs"]
    return sum(
        m["runs"]
        if m["fall_time"] is not None
        else sum(o["fall_time"] is not None for o in m["pushes"])
        for m in evaluation["modes"].values()
    )
