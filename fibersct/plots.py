"""Figures: a focal plane with its arms, a coordination schedule at a few instants, the
assignments of several methods, and the study's metrics against the population."""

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

__all__ = ["draw_plane", "plot_assignments", "plot_metric", "plot_schedule", "schedule_poses"]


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
    frames = [poses.copy()]
    moving: list[set] = [set()]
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


def plot_assignments(focal_plane: FocalPlane, targets, assignments: dict, path: str | Path,
                     collisions: dict | None = None) -> Path:
    """Write a PNG with one panel per assigner: arms in their final poses, every target as a
    cross, positioners whose final pose collides with a neighbour's in red."""
    names = list(assignments)
    columns = min(3, len(names))
    rows = -(-len(names) // columns)
    size = 3.6 if focal_plane.n_positioners < 100 else 5.0
    fig, axes = plt.subplots(rows, columns, figsize=(size * columns, size * rows),
                             squeeze=False)
    for ax in axes.flat[len(names):]:
        ax.set_visible(False)
    for ax, name in zip(axes.flat, names):
        assignment = assignments[name]
        colliding = set((collisions or {}).get(name, ()))
        draw_plane(ax, focal_plane, assignment.poses, colliding, targets.xy)
        ax.set_title(f"{name}: {assignment.n_assigned} of {len(targets)} targets", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_metric(rows: list[dict], metric: str, path: str | Path, ylabel: str,
                log: bool = False, title: str = "") -> Path:
    """Write a PNG of a summary metric against the population, one line per assigner: the
    median with markers, the 10th–90th percentile range shaded, the mean dashed (the paper's
    figures plot the average over scenarios)."""
    fig, ax = plt.subplots(figsize=(5.6, 3.8))
    assigners = list(dict.fromkeys(r["assigner"] for r in rows))
    for k, assigner in enumerate(assigners):
        mine = [r for r in rows if r["assigner"] == assigner
                and r[f"{metric}_median"] is not None]
        if not mine:
            continue
        colour = f"C{k}"
        x = [r["population"] for r in mine]
        ax.plot(x, [r[f"{metric}_median"] for r in mine], "o-", color=colour, label=assigner)
        ax.plot(x, [r[f"{metric}_mean"] for r in mine], "--", color=colour, lw=0.8)
        ax.fill_between(x, [r[f"{metric}_p10"] for r in mine],
                        [r[f"{metric}_p90"] for r in mine], color=colour, alpha=0.12, lw=0)
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("positioners")
    ax.set_ylabel(ylabel)
    ax.set_title(title or f"{ylabel}: median (line), mean (dashed), 10–90 % (band)",
                 fontsize=8)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
