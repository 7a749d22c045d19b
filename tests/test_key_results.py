"""docs/key_results.md's tables are what the simulation gives today: every shipped
controller in both modes, the 20-cycle walk and the paper's pushes, as `biogait simulate` runs them
(controller/key_results.py, which writes them). A change to the closed loop's
arithmetic (its integrator, its compiled code, the contact law) that moves a shipped
controller's outcome by more than the tables' rounding fails here."""

from __future__ import annotations

from pathlib import Path

from biogait.controller.key_results import key_results, markdown, readme_section

PAGE = Path(__file__).resolve().parents[1] / "docs" / "key_results.md"


def test_the_readmes_key_results_are_todays(model):
    assert readme_section(PAGE) == markdown(key_results(model), model)
