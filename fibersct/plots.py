"""Figures: a focal plane with its arms, a coordination schedule at a few instants."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; no display needed

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import shapely  # noqa: E402
from matplotlib.patches import Polygon as PolygonPatch  # noqa: E402

from models.focal_plane import FocalPlane  # noqa: E402
from models.geometry import arm_polygons  # noqa: E402

__all__ = ["draw_plane", "plot_schedule", "schedule_poses"]


def draw_plane(ax, focal_plane: FocalPlane, poses: np.ndarray, highlight=(), targets=None):
    """Draw every positioner's workspace and arms in ``poses`` ((n, 2) degrees) on ``ax``."""
    spec = focal_plane.spec
    for i, center in enumerate(focal_plane.centers):
        ax.add_patch(plt.Circle(center, spec.r_max_mm, fill=False, lw=0.4, color="0.8"))
        colour = "tab:red" if i in highlight else "tab:blue"
        for arm in arm_polygons(spec, center, poses[i, 0], poses[i, 1]):
            if isinstance(arm, shapely.Polygon):
                ax.add_patch(PolygonPatch(np.asarray(arm.exterior.coords), closed=True,
                                          alpha=0.55, color=colour, lw=0))
        ax.plot(*center, "k.", ms=2)
    if targets is not None:
        ax.plot(targets[:, 0], targets[:, 1], "x", color="tab:green", ms=4)
    extent = focal_plane.centers
    margin = spec.r_max_mm + 3
    ax.set_xlim(extent[:, 0].min() - margin, extent[:, 0].max() + margin)
    ax.set_ylim(extent[:, 1].min() - margin, extent[:, 1].max() + margin)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def schedule_poses(focal_plane: FocalPlane, schedule) -> tuple[list[np.ndarray], list[set]]:
    """Poses of every positioner after each event of a schedule (a moving positioner is drawn
    halfway along its move), and the positioners moving at that instant."""
    automata = schedule.automata
    owner = {e: i for i, a in automata.items() for e in a.automaton.events}
    state = {i: a.home_state for i, a in automata.items()}
    poses = np.array(focal_plane.home_poses, dtype=float)
    frames, moving = [poses.copy()], [set()]
    for event in schedule.events:
        i = owner[event]
        a = automata[i].automaton
        row = slice(a.offsets[state[i]], a.offsets[state[i] + 1])
        k = np.flatnonzero(a.event[row] == a.event_index(event))[0]
        state[i] = int(a.dst[row][k])
        for j, s in state.items():
            move = automata[j].move_of_state[s]
            waypoints = automata[j].waypoints
            poses[j] = waypoints[automata[j].state_region[s]] if move[0] < 0 else \
                (waypoints[move[0]] + waypoints[move[1]]) / 2
        frames.append(poses.copy())
        moving.append({j for j, s in state.items() if automata[j].move_of_state[s][0] >= 0})
    return frames, moving


def plot_schedule(focal_plane: FocalPlane, schedule, path: str | Path, instants: int = 4,
                  targets=None, title: str = "") -> Path:
    """Write a PNG of the arms at ``instants`` moments of a schedule (start, end, and evenly
    spaced events between); moving positioners in red."""
    frames, moving = schedule_poses(focal_plane, schedule)
    picks = np.unique(np.linspace(0, len(frames) - 1, instants).round().astype(int))
    fig, axes = plt.subplots(1, picks.size, figsize=(3.2 * picks.size, 3.4))
    axes = np.atleast_1d(axes)
    for ax, k in zip(axes, picks):
        draw_plane(ax, focal_plane, frames[k], moving[k], targets)
        ax.set_title(f"after {k} of {len(frames) - 1} events", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
