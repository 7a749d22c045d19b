"""Figures of a push sweep (:mod:`.robustness`) as PNG files: the paper's Fig. 6
(``push_amplitude.png``: joint RMSE against amplitude with linear fits and R², mean tilt and
speed against amplitude), its Fig. 5 (``push_histories.png``: tilt, speed and joint error
over time per push) and ``survivable_push.png`` (the largest survivable push against the
onset, with the gait sensitivity norm when the sweep has the stability measures)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure  # no pyplot: no backend to choose, no global state


def draw_sweep_figures(
    folder: Path,
    runs: list[dict],
    survivable: list[dict],
    summary: dict,
    histories: list[dict] = (),
) -> None:
    """The sweep's three figures into ``folder`` (Fig. 5 only with ``histories``)."""
    who = f"{Path(summary['controller_file']).stem} controller, {summary['mode']} torques"
    fig = Figure(figsize=(14, 4))
    axes = fig.subplots(1, 3)
    for sign, label, color in ((1, "forward", "C0"), (-1, "backward", "C1")):
        walked = [r for r in runs if np.sign(r["force"]) in (sign, 0) and not r["fell"]]
        if len(walked) < 2:
            continue
        a = np.abs([r["force"] for r in walked])
        for ax, key in zip(axes, ("rmse_deg", "mean_tilt_deg", "mean_speed")):
            y = np.array([r[key] for r in walked])
            ax.plot(a, y, "o", color=color, label=label, alpha=0.6)
            ax.set_ylabel(
                {
                    "rmse_deg": "RMSE (deg)",
                    "mean_tilt_deg": "tilt (deg)",
                    "mean_speed": "speed (m/s)",
                }[key]
            )
            if key == "rmse_deg" and np.ptp(a) > 0:
                slope, intercept = np.polyfit(a, y, 1)
                fit = slope * a + intercept
                r2 = 1 - np.sum((y - fit) ** 2) / max(np.sum((y - y.mean()) ** 2), 1e-30)
                ax.plot(
                    np.sort(a),
                    slope * np.sort(a) + intercept,
                    "--",
                    color=color,
                    label=f"{label} fit, R² = {r2:.2f}",
                )
    for ax, title in zip(
        axes,
        ("joint-angle RMSE (deg, mean of joints)", "mean pelvis tilt (deg)", "mean speed (m/s)"),
    ):
        ax.set_xlabel("push amplitude (N), walked runs")
        ax.set_title(title)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.suptitle(who)
    fig.tight_layout()
    fig.savefig(folder / "push_amplitude.png", dpi=110)
    if histories:
        fig = Figure(figsize=(9, 8))
        axes = fig.subplots(3, 1, sharex=True)
        for h in histories:
            fate = f"fell at {h['fall_time']:.2f} s" if h["fall_time"] is not None else "walked"
            for ax, key in zip(axes, ("error", "tilt", "speed")):
                ax.plot(h["t"], h[key], lw=0.8, label=f"{h['force']:g} N, {fate}")
        for ax, label in zip(
            axes, ("mean |angle - data| (deg)", "pelvis tilt (deg)", "forward speed (m/s)")
        ):
            ax.set_ylabel(label)
        axes[0].legend(fontsize=7)
        for ax in axes:
            ax.set_xlabel("time (s)")
            ax.xaxis.set_tick_params(labelbottom=True)
        fig.suptitle(f"{who}: pushes of 0.2 s")
        fig.tight_layout()
        fig.savefig(folder / "push_histories.png", dpi=110)
    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    for label in ("forward", "backward"):
        rows = [s for s in survivable if s["direction"] == label]
        ax.plot(
            [s["onset"] for s in rows],
            [s["largest_survivable_push"] for s in rows],
            "o-",
            label=label,
        )
    ax.set_xlabel("push onset (s)")
    ax.set_ylabel("largest survivable push (N)")
    ax.legend(loc="upper left")
    if summary.get("stability", {}).get("largest_floquet_multiplier") is not None:
        norms = summary["stability"]["gait_sensitivity_norm"]
        twin = ax.twinx()
        twin.plot(
            [g["onset"] for g in norms],
            [g["norm_per_newton"] for g in norms],
            "k--",
            lw=1,
            label="gait sensitivity norm",
        )
        twin.set_ylabel("gait sensitivity norm (per N)")
        twin.legend(loc="upper right")
        ax.set_title(
            "largest Floquet multiplier "
            f"{summary['stability']['largest_floquet_multiplier']:.3f} at every onset",
            fontsize=9,
        )
    fig.suptitle(who)
    fig.tight_layout()
    fig.savefig(folder / "survivable_push.png", dpi=110)
