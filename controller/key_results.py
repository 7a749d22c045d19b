"""The shipped controllers' key results, as docs/key_results.md's tables give them: each
controller in each mode, 20 unpushed cycles (the outcome, each joint's RMSE from the data,
the peak vertical ground reaction force, the contact pattern) and 6 cycles with each of the
paper's pushes (0.2 s on the trunk at 1.5 s), as ``biogait simulate`` runs them
(:func:`~.evaluation.simulate_controller`).

``python -m biogait.controller.key_results docs/key_results.md`` rewrites that page's
tables between its ``key-results`` markers; tests/test_key_results.py checks that they are
what this module gives.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..atomic import write_text_atomically
from ..model import GeneratedModel, load
from .body import body_mass, peak_loads
from .contact_pattern import NORMATIVE_PATTERN, human_pattern
from .defaults import PUSH_DURATION, PUSH_START
from .evaluation import simulate_controller
from .parameters import SHIPPED, load_controller
from .reference import model_gait
from .simulation import MODES, Push, tracked_reference_and_start

WALK_CYCLES = 20
PUSH_CYCLES = 6
PUSHES = (150.0, -150.0, 300.0)  # N, the paper's: + forward
BEGIN, END = "<!-- key-results:begin -->", "<!-- key-results:end -->"


@dataclass(frozen=True)
class KeyResult:
    """One controller in one mode: the walk's outcome ("walks" or "falls"), the joints'
    RMSE range (deg), the peak vertical force (body weights) and joint moment (N m, the
    largest over the joints), the contact pattern (None without a steady cycle) and each
    push's outcome in words."""

    controller: str
    mode: str
    outcome: str
    rmse_range: tuple[float, float]
    peak_bw: float
    peak_moment: float
    contact: object
    pushes: tuple[str, ...]


def peaks(model: GeneratedModel, run: dict) -> tuple[float, float]:
    """A run's peak vertical force of either foot (BW) and largest joint moment (N m)."""
    force, moment = peak_loads(model, run)
    return force, moment * body_mass(model)


def push_outcome(model: GeneratedModel, result) -> str:
    """A pushed run (a :class:`~.evaluation.SimulationResult`) in the table's words, with
    its peak force and moment until the end or the fall."""
    summary = result.summary
    force, moment = peaks(model, result.run)
    loads = f" ({force:.1f} BW, {moment:,.0f} N m)"
    if summary["fall_time"] is not None:
        return f"falls at {summary['fall_time']:.2f} s" + loads
    if summary["recovery_time"] is None:
        return "survives, not back in its bands" + loads
    return f"survives, recovers in {summary['recovery_time']:.2f} s" + loads


def key_result(model: GeneratedModel, name: str, mode: str) -> KeyResult:
    """The key result of the shipped controller ``name`` in ``mode``."""
    controller = load_controller(SHIPPED[name], model)
    reference, x0, _ = tracked_reference_and_start(model, controller)
    data = model_gait(model)
    walk = simulate_controller(model, controller, reference, x0, WALK_CYCLES, data, mode)
    rmse = np.array(list(walk.summary["rmse_deg"].values()))
    pushes = tuple(
        push_outcome(
            model,
            simulate_controller(
                model,
                controller,
                reference,
                x0,
                PUSH_CYCLES,
                data,
                mode,
                Push(force, PUSH_START, PUSH_DURATION),
            ),
        )
        for force in PUSHES
    )
    return KeyResult(
        name,
        mode,
        "walks" if walk.summary["fall_time"] is None else "falls",
        (float(rmse.min()), float(rmse.max())),
        *peaks(model, walk.run),
        walk.pattern,
        pushes,
    )


def key_results(model: GeneratedModel | None = None) -> list[KeyResult]:
    """Every shipped controller in every mode."""
    model = model or load()
    return [key_result(model, name, mode) for name in SHIPPED for mode in MODES]


def markdown(results: list[KeyResult], model: GeneratedModel | None = None) -> str:
    """The two tables: outcomes and pushes, then the contact patterns beside the data's and
    the normative one."""
    model = model or load()
    rows = [
        "| controller | mode | 20 cycles | RMSE from the data (deg, the six joints) | "
        "peak vertical GRF (BW) | peak joint moment (N m) | "
        + " | ".join(f"{f:+g} N".replace("-", "−") for f in PUSHES)
        + " |",
        "|---|---|---|---|---|---|" + "---|" * len(PUSHES),
    ]
    for r in results:
        rows.append(
            f"| `{r.controller}` | {r.mode} | {r.outcome} | {r.rmse_range[0]:.2f}–"
            f"{r.rmse_range[1]:.2f} | {r.peak_bw:.1f} | {r.peak_moment:,.0f} | "
            + " | ".join(r.pushes)
            + " |"
        )
    human = human_pattern(model, model_gait(model))
    rows += [
        "",
        "| controller | mode | right stance (%) | left stance (%) | double support "
        "(%) | left toe-off | left heel strike | right toe-off | peak vertical GRF, "
        "right / left (BW) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label, pattern in (("human data", human), ("normative", NORMATIVE_PATTERN)):
        rows.append(f"| {label} | | " + _pattern_cells(pattern) + " | |")
    for r in results:
        cells = (
            _pattern_cells(r.contact)
            + " | "
            + " / ".join(f"{r.contact.peak_vertical_bw[s]:.1f}" for s in ("r", "l"))
            if r.contact
            else " | ".join(["—"] * 7)
        )
        rows.append(f"| `{r.controller}` | {r.mode} | {cells} |")
    return "\n".join(rows) + "\n"


def _pattern_cells(pattern) -> str:
    return " | ".join(
        f"{100 * v:.1f}"
        for v in (
            pattern.stance["r"],
            pattern.stance["l"],
            pattern.double_support,
            pattern.events["LTO"],
            pattern.events["LHS"],
            pattern.events["RTO"],
        )
    )


def readme_section(readme: Path) -> str:
    """The text of a page (docs/key_results.md) between the key-results markers."""
    text = Path(readme).read_text(encoding="utf-8")
    return text.split(BEGIN, 1)[1].split(END, 1)[0].lstrip("\n")


def write_readme(readme: Path, section: str) -> None:
    """Replace a page's key-results section by ``section``, atomically."""
    text = Path(readme).read_text(encoding="utf-8")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    write_text_atomically(Path(readme), f"{head}{BEGIN}\n{section}{END}{tail}")


if __name__ == "__main__":
    write_readme(Path(sys.argv[1]), markdown(key_results()))
    print(f"key results written into {sys.argv[1]}")
