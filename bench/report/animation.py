"""An animated GIF of one case: the arm moving past the obstacle (matplotlib + Pillow).

Small on purpose (a report holds several): one frame every ``stride`` steps, 100 dpi, a
5-inch figure, an adaptive palette; ``fps`` frames per second of GIF.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..errors import OptionError
from .figures.arm import MM, draw_obstacles, joint_positions, workspace_limits
from .figures.style import plt

#: most frames one GIF holds: a 16,000-step run once took minutes and grew memory by
#: about 10 MB/s; beyond it the stride grows
MAX_FRAMES = 160


def frame_stride(steps: int, stride: int, max_frames: int = MAX_FRAMES) -> int:
    """Steps per frame: ``stride``, or more so that ``steps + 1`` poses fit in
    ``max_frames`` frames (the last pose is always added)."""
    if stride < 1:
        raise OptionError.must_be("write_gif: stride", stride, ">= 1")
    return max(stride, -(-(steps + 1) // max(1, max_frames - 1)))


def write_gif(
    sc: Any,
    traj: pd.DataFrame,
    path: Path,
    title: str,
    stride: int = 4,
    fps: int = 10,
    dpi: int = 100,
    max_frames: int = MAX_FRAMES,
) -> Path:
    """Animate ``traj`` (a trajectory frame of scenario ``sc``) into ``path`` (a .gif),
    one frame every ``frame_stride(len(traj), stride, max_frames)`` steps."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    stride = frame_stride(len(traj), stride, max_frames)
    pos = joint_positions(sc, traj) * MM  # (steps + 1, n + 1, 2) mm
    t = np.append(traj["t"].to_numpy(), traj["t"].iloc[-1] + sc.control.dt)
    danger = np.stack(
        [traj[c].to_numpy(dtype=bool) for c in traj.columns if c.startswith("danger_")], axis=1
    )
    danger = np.vstack([danger, danger[-1:]])
    frames = list(range(0, len(pos), stride))
    if frames[-1] != len(pos) - 1:
        frames.append(len(pos) - 1)

    xlim, ylim = workspace_limits([("", sc, traj)])
    aspect = (ylim[1] - ylim[0]) / (xlim[1] - xlim[0])
    fig, ax = plt.subplots(figsize=(5.0, 5.0 * aspect + 0.9), layout="constrained")
    ax.grid(False)  # grid lines dither in the GIF palette and cost bytes
    draw_obstacles(ax, sc)
    ax.plot(traj["des_x"] * MM, traj["des_y"] * MM, "k--", lw=1.0, label="desired path")
    ax.plot([0], [0], "k^", ms=8)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title(title, fontsize=9)
    (ghost,) = ax.plot([], [], "-", color="0.7", lw=1.0, label="initial pose")
    (trace,) = ax.plot([], [], "-", color="tab:red", lw=1.0, label="end effector")
    links = [
        ax.plot([], [], "-", lw=3.0, solid_capstyle="round")[0] for _ in range(pos.shape[1] - 1)
    ]
    (joints,) = ax.plot([], [], "ko", ms=3)
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=8)
    fig.legend(loc="outside lower center", ncols=3, fontsize=7, frameon=False)
    ghost.set_data(pos[0, :, 0], pos[0, :, 1])
    fig.canvas.draw()  # lay out once, then freeze it: per-frame layout is slow
    fig.set_layout_engine("none")

    def draw(k: int) -> list:
        p = pos[k]
        for li, line in enumerate(links):
            line.set_data(p[li : li + 2, 0], p[li : li + 2, 1])
            line.set_color("tab:red" if danger[k, li] else "tab:blue")
        joints.set_data(p[:-1, 0], p[:-1, 1])
        trace.set_data(pos[: k + 1, -1, 0], pos[: k + 1, -1, 1])
        in_danger = ", ".join(f"L{li + 1}" for li in np.flatnonzero(danger[k])) or "none"
        clock.set_text(f"t = {t[k]:5.2f} s   links in danger (red): {in_danger}")
        return [*links, joints, trace, clock]

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    anim.save(path, writer=PillowWriter(fps=fps), dpi=dpi)
    plt.close(fig)
    return path
