"""The README's Key results are what the simulation gives today: for every shipped
controller in both modes, the 20-cycle walk (its RMSE range and peak vertical GRF) and the
paper's pushes, as `biogait simulate` runs them (`controller.evaluation.simulate_controller`).
A change to the closed loop's arithmetic (its integrator, its compiled code) that moves a
shipped controller's outcome by more than the table's rounding fails here."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from biogait.controller.evaluation import simulate_controller
from biogait.controller.parameters import controller_path, load_controller
from biogait.controller.reference import load_fourier_csv
from biogait.controller.simulation import Push, tracked_reference_and_start

README = Path(__file__).resolve().parents[1] / "README.md"
BODY_WEIGHT = 66.5 * 9.81  # N, as the table says
PUSHES = (150.0, -150.0, 300.0)  # the table's last three columns


def key_results() -> list[list[str]]:
    """The rows of the README's first Key results table, cells stripped."""
    text = README.read_text()
    section = text[text.index("## Key results"):text.index("The contact pattern of the same")]
    rows = [[cell.strip() for cell in line.strip().strip("|").split("|")]
            for line in section.splitlines() if line.startswith("| `")]
    assert len(rows) == 8
    return rows


def _outcome(summary: dict) -> str:
    """A pushed run in the table's words."""
    if summary["fall_time"] is not None:
        return f"falls at {summary['fall_time']:.2f} s"
    if summary["recovery_time"] is None:
        return "survives, not back in its bands"
    return f"survives, recovers in {summary['recovery_time']:.2f} s"


@pytest.mark.parametrize("row", key_results(), ids=lambda row: f"{row[0]}-{row[1]}")
def test_the_key_results_are_todays(model, row):
    name, mode = row[0].strip("`"), row[1]
    controller = load_controller(controller_path(name), tuple(model.actuated))
    reference, x0, _ = tracked_reference_and_start(model, controller)
    data = load_fourier_csv()
    walk = simulate_controller(model, controller, reference, x0, 20, data, mode).summary
    assert row[2] == ("walks" if walk["fall_time"] is None else "falls")
    rmse = np.array(list(walk["rmse_deg"].values()))
    assert row[3] == f"{rmse.min():.2f}–{rmse.max():.2f}"
    peak = max(side["vertical"] for side in walk["peak_grf"].values()) / BODY_WEIGHT
    assert row[4] == f"{peak:.1f}"
    for force, cell in zip(PUSHES, row[5:]):
        pushed = simulate_controller(model, controller, reference, x0, 6, data, mode,
                                     Push(force, 1.5, 0.2)).summary
        assert cell == _outcome(pushed), f"{force:+g} N"
