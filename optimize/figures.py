"""The figure of a controller search (``biogait optimize --robust``) as a PNG file
(matplotlib, no display needed): ``search.png``."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure  # no pyplot: no backend to choose, no global state


def search_figure(path: Path, search: dict):
    """The best cost and the runs that fall against the number of controllers simulated
    (``search``: metrics.json's ``controller_search``), the start's cost marked."""
    history = search["history"]
    evaluations = [h["evaluations"] for h in history]
    fig = Figure(figsize=(7, 4))
    cost, falls = fig.subplots(2, 1, sharex=True)
    cost.semilogy(evaluations, [h["best_cost"] for h in history], "k.-")
    cost.axhline(search["start"]["cost"], color="tab:red", lw=0.8, label="start")
    cost.set_ylabel("best cost")
    cost.legend()
    falls.step(evaluations, [h["falls"] for h in history], "k-", where="post")
    falls.set_ylabel("runs of the best\nthat fall")
    falls.set_xlabel("controllers simulated")
    cost.set_title(f"the controller search: CMA-ES, seed {search['seed']}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
