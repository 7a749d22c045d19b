"""The mesh check: is the collocated gait the model's, or only its mesh's?

The solution on ``mesh`` intervals is interpolated onto a finer mesh (its states by the
interval polynomials, its accelerations linearly between the collocation points, both
periodic) and solved again there, the last smoothing stage only. The check compares the two
optima: J, each joint's largest and root-mean-square distance over the cycle (deg), the
pelvis tilt's largest, and how far the gait events moved (% of the cycle) in their contact
patterns. (Holding the solution's torques instead and collocating the motion they make is no
check: with the torques interpolated, the open loop has no periodic motion nearby, and Ipopt
finds the square system infeasible.)
"""

from __future__ import annotations

import numpy as np

from .report import gait_figures
from .solve import GaitSolution, solve_gait
from .transcription import GaitCollocation


def refined_guess(
    coarse: GaitCollocation, solution: GaitSolution, fine: GaitCollocation
) -> np.ndarray:
    """Ipopt's z̃ on ``fine`` from ``solution`` on ``coarse``."""
    period = coarse.problem.period
    states = coarse.interpolate(solution.states, fine.times)
    times = np.r_[coarse.times[1:] - period, coarse.times[1:]]
    doubled = np.hstack([solution.accelerations, solution.accelerations])
    accelerations = np.array([np.interp(fine.times[1:], times, row) for row in doubled])
    return fine.pack(states, accelerations)


def mesh_check(
    coarse: GaitCollocation,
    solution: GaitSolution,
    mesh: int,
    options: dict | None = None,
    progress=None,
) -> dict:
    """The check on ``mesh`` intervals (module docstring), JSON-ready; its solution under
    ``"solution"`` (not JSON)."""
    problem = coarse.problem
    fine = GaitCollocation(problem, mesh, coarse.degree, coarse.point_functions)
    refined = solve_gait(
        fine,
        refined_guess(coarse, solution, fine),
        options,
        stages=(solution.smoothing,),
        progress=progress,
    )
    before = gait_figures(coarse, solution.scaled, solution.smoothing)
    after = gait_figures(fine, refined.scaled, refined.smoothing)
    model = problem.model
    times = np.arange(0.0, problem.period, 1e-3)
    apart = np.rad2deg(
        np.abs(coarse.interpolate(solution.states, times) - fine.interpolate(refined.states, times))
    )
    events = {}
    if before["contact_pattern"] and after["contact_pattern"]:
        events = {
            event: 100
            * (
                after["contact_pattern"]["events"][event]
                - before["contact_pattern"]["events"][event]
            )
            for event in before["contact_pattern"]["events"]
        }
    return {
        "mesh": mesh,
        "status": refined.status,
        "success": refined.success,
        "iterations": refined.iterations,
        "wall_time": refined.wall_time,
        "objective": after["objective"],
        "objective_change": after["objective"] / before["objective"] - 1,
        "joints_apart_deg": dict(
            zip(model.actuated, apart[model.actuated_index].max(axis=1).tolist())
        ),
        "joints_apart_rms_deg": dict(
            zip(model.actuated, np.sqrt((apart[model.actuated_index] ** 2).mean(axis=1)).tolist())
        ),
        "tilt_apart_deg": float(apart[model.tilt_index].max()),
        "events_moved_percent": events,
        "solution": refined,
    }


class MeshCheckThread:
    """:func:`mesh_check` run in a thread beside other work (the controller search, whose
    workers are processes: Ipopt releases the GIL, so the check takes a share of the cores
    instead of minutes of its own), or where :meth:`result` is first asked for.

    Start it only after the CasADi graphs the other work needs are built and after any
    process pool it uses has forked its workers: CasADi's symbolic objects are not
    thread-safe, and a process forked while the thread runs may inherit its locks."""

    def __init__(
        self,
        coarse: GaitCollocation,
        solution: GaitSolution,
        mesh: int,
        options: dict | None = None,
        progress=None,
    ):
        import threading

        self._run = lambda: mesh_check(coarse, solution, mesh, options, progress)
        self._outcome: dict = {}
        self._thread = threading.Thread(target=self._target, name="mesh check", daemon=True)

    def _target(self) -> None:
        try:
            self._outcome["check"] = self._run()
        except BaseException as error:  # re-raised by result(), in the caller's thread
            self._outcome["error"] = error

    def start(self) -> None:
        self._thread.start()

    def result(self) -> dict:
        """The check's result (running it now if it was never started); its error raised."""
        if self._thread.ident is None:
            self._target()
        else:
            self._thread.join()
        if "error" in self._outcome:
            raise self._outcome["error"]
        return self._outcome["check"]
