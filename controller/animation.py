"""Stick-figure animation of a simulation run (GIF; MP4 too where ffmpeg is present, on
the PATH or from the ``video`` extra's imageio-ffmpeg).

Reads a run folder's ``trajectory.npz``. The bodies are drawn from joint to joint by
planar forward kinematics of the model manifest: a body's angle is its parent's plus its
joint's, and a joint sits at ``joint_in_parent`` in the parent's frame; a body is also drawn
from its origin to each of its plain points (the trunk to the push point). Each foot's ground
reaction force is an arrow from its loaded spheres (1 m per 2 kN), and a push on the push
point is an arrow (1 m per 500 N) while it acts.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure  # no pyplot: no backend to choose, no global state
from PIL import Image

from ..atomic import SIGNATURE
from ..legs import foot_body
from ..model import GeneratedModel
from .ground import LEVEL, GroundModel
from .results import TRAJECTORY, read_trajectory

GRF_SCALE = 1 / 2000.0  # m per N
PUSH_SCALE = 1 / 500.0  # m per N


def body_frames(model: GeneratedModel, q: np.ndarray):
    """{body: (origin (2,), angle)} in the ground frame for coordinates q."""
    p = dict(zip(model.parameter_names, model.default_parameters))
    frames = {}
    for body in model.manifest["bodies"]:  # parents come before their children
        name = body["name"]
        if body["parent"] is None:
            origin = np.array([q[model.forward_index], q[model.height_index]])
            frames[name] = (origin, q[model.tilt_index])
            continue
        parent_origin, parent_angle = frames[body["parent"]]
        c, s = np.cos(parent_angle), np.sin(parent_angle)
        offset = np.array([p[f"{name}.joint_x"], p[f"{name}.joint_y"]])
        origin = parent_origin + np.array([[c, -s], [s, c]]) @ offset
        frames[name] = (origin, parent_angle + q[model.coordinates.index(body["joint"])])
    return frames


def ffmpeg_executable() -> str | None:
    """ffmpeg on the PATH, else the one the ``imageio-ffmpeg`` package ships (the
    ``video`` extra), else None."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    return imageio_ffmpeg.get_ffmpeg_exe()


class TrajectoryError(ValueError):
    """A trajectory that cannot be drawn: what is missing or not finite."""


def drawable_trajectory(
    model: GeneratedModel, data: dict[str, np.ndarray]
) -> dict[str, np.ndarray]:
    """The columns of ``data`` that an animation draws (time, the coordinates, each
    point's force), checked: every column present, time increasing; cut before the first
    sample with a value that is not finite (a run that diverged). TrajectoryError if fewer
    than two samples remain."""
    needed = ["time", *model.coordinates] + [
        f"{pt['name']}_{axis}" for pt in model.manifest["points"] for axis in ("fx", "fy")
    ]
    missing = [name for name in needed if name not in data]
    if missing:
        raise TrajectoryError(f"no column {missing[0]!r}")
    table = np.array([data[name] for name in needed], dtype=float)
    finite = np.all(np.isfinite(table), axis=0)
    usable = len(finite) if finite.all() else int(np.argmin(finite))
    if usable < 2:
        raise TrajectoryError(
            f"{usable} finite sample(s) before the first that is not finite; nothing to draw"
        )
    if np.any(np.diff(table[0, :usable]) <= 0):
        raise TrajectoryError("its time column does not increase")
    return {name: row[:usable] for name, row in zip(needed, table)}


def animate(
    model: GeneratedModel,
    run_dir: Path,
    gif: Path,
    fps: int = 25,
    speed: float = 1.0,
    mp4: Path | None = None,
    ground: GroundModel = LEVEL,
) -> list[Path]:
    """Write the run as a .gif at ``gif`` and, if ``mp4`` is given (ffmpeg is needed), as
    an .mp4 there, the feet on ``ground`` (:mod:`.ground`, the run's); both carry biogait's
    signature. Returns the files."""
    data = drawable_trajectory(model, read_trajectory(Path(run_dir) / TRAJECTORY))
    t = data["time"]
    frame_times = np.arange(t[0], t[-1], speed / fps)
    rows = np.searchsorted(t, frame_times)
    q_all = np.array([data[c] for c in model.coordinates])
    points = model.manifest["points"]
    p = model.default_parameters
    fig = Figure(figsize=(8, 4.5))
    canvas = FigureCanvasAgg(fig)
    ax = fig.subplots()

    def draw(k):
        ax.clear()
        i = rows[k]
        q = q_all[:, i]
        frames = body_frames(model, q)
        for body in model.manifest["bodies"]:
            if body["parent"] is not None:
                a, b = frames[body["parent"]][0], frames[body["name"]][0]
                ax.plot([a[0], b[0]], [a[1], b[1]], "k-", lw=2)
        positions = np.array(model["points"](q, np.zeros_like(q), p)[0])
        for j, pt in enumerate(points):  # the trunk and any other body up to its points
            if j not in model.sphere_indices:
                origin = frames[pt["body"]][0]
                ax.plot([origin[0], positions[0, j]], [origin[1], positions[1, j]], "k-", lw=3)
        for side, color in (("r", "C0"), ("l", "C1")):
            body = foot_body(model, side)
            ids = [j for j, pt in enumerate(points) if pt["body"] == body]
            origin = frames[body][0]
            for j in ids:  # the foot: ankle to each sphere
                ax.plot(
                    [origin[0], positions[0, j]],
                    [origin[1], positions[1, j]],
                    "-",
                    color=color,
                    lw=2,
                )
            fx = sum(data[f"{points[j]['name']}_fx"][i] for j in ids)
            fy = sum(data[f"{points[j]['name']}_fy"][i] for j in ids)
            if fy > 1:
                at = positions[:, ids].mean(axis=1)
                ax.arrow(
                    at[0],
                    float(ground.height_at(at[0])),
                    fx * GRF_SCALE,
                    fy * GRF_SCALE,
                    color=color,
                    width=0.005,
                    length_includes_head=True,
                )
        push = model.push_index
        if push is not None and abs(data["push_fx"][i]) > 0:
            at = positions[:, push]
            ax.arrow(
                at[0] - data["push_fx"][i] * PUSH_SCALE,
                at[1],
                data["push_fx"][i] * PUSH_SCALE,
                0,
                color="C3",
                width=0.01,
                length_includes_head=True,
            )
        centre = q[model.forward_index]
        xs = np.linspace(centre - 1.0, centre + 1.0, 201)
        surface = [float(ground.height_at(x)) for x in xs]
        ax.plot(xs, surface, color="0.5", lw=1)
        ax.set_xlim(centre - 1.0, centre + 1.0)
        ax.set_ylim(min(surface) - 0.1, max(surface) + 1.6)
        ax.set_aspect("equal")
        ax.set_title(f"t = {t[i]:.2f} s")

    images = []  # each frame drawn once, for both files
    for k in range(len(rows)):
        draw(k)
        canvas.draw()
        images.append(np.asarray(canvas.buffer_rgba())[:, :, :3].copy())
    frames = [Image.fromarray(image) for image in images]
    frames[0].save(
        gif,
        format="GIF",
        save_all=True,
        append_images=frames[1:],
        duration=round(1000 / fps),
        loop=0,
        comment=SIGNATURE.encode(),
    )
    written = [Path(gif)]
    if mp4 is not None:
        height, width = images[0].shape[:2]
        encoder = [
            ffmpeg_executable(),
            "-y",
            "-loglevel",
            "error",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "-s",
            f"{width}x{height}",
            "-r",
            str(fps),
            "-i",
            "-",
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            "-pix_fmt",
            "yuv420p",
            "-metadata",
            f"comment={SIGNATURE}",
            "-f",
            "mp4",
            str(mp4),
        ]
        subprocess.run(
            encoder,
            input=b"".join(image.tobytes() for image in images),
            check=True,
            capture_output=True,
        )
        written.append(Path(mp4))
    return written
