"""The figure of a robust tuning as a PNG file (matplotlib, no display needed):
``tuning.png``."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure  # no pyplot: no backend to choose, no global state


def tuning_figure(path: Path, metrics: dict):
    """The best cost of a robust tuning (``metrics``: its metrics.json) against the number of
    simulated gain sets, the start's cost marked."""
    history = metrics["search"]["history"]
    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    ax.semilogy([h["evaluations"] for h in history], [h["best_cost"] for h in history],
                "k.-")
    ax.axhline(metrics["start"]["cost"], color="tab:red", lw=0.8, label="start")
    ax.set_xlabel("simulated gain sets")
    ax.set_ylabel("best cost (falls, late recoveries, J / J_start)")
    ax.legend()
    ax.set_title(f"robust tuning of {Path(metrics['controller_file']).stem}, "
                 f"{' and '.join(metrics['modes'])} torques")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
