"""SDSS-V robots, as the kaiju comparison of docs/hybrid.md draws them: every robot home.

Layouts: hexagonal planes of 37, 127 and 547 ``SDSS_V`` robots and a 500-robot plane (the
first 500 cells of the hexagonal spiral: the SDSS wok's own layout file is not in the project,
so this stands in for it). Targets: for each robot a random pose, alpha and beta uniform over
their limits; robots whose pose collides with a neighbour's are drawn again until no final
poses collide (what the kaiju comparison did). Each plane is planned by each of
:data:`PLANNERS` (the reverse hybrid planner with equal priorities in two settings, and the
lattice planner), ``--seeds`` fields per layout.

A row gives the robots that reached their targets, the runs in which all did, CPU seconds
(median and range), the plan's duration at the spec's 30 rpm (median and range) against the
lower bound (the slowest robot's solo move; from rest to rest for the plans retimed within
the acceleration limits), the largest joint acceleration of the recorded plans (the spec's
limit is 1800°/s²; the speed-limited plans change speed within a frame), and collisions in
continuous time (the simulator's count; for the lattice planner,
:func:`models.plans.replay_plan` of its plan).
``--polygons`` adds an independent check (shapely polygons of the colliding arms, grown by
the collision buffer, at every frame and midpoint) on the layouts up to 127 robots, and on every
layout for the lattice planner (whose plans last seconds, not the field's 30).

Peer: kaiju (SDSS-V's planner, MDP2 mode) is not on the package index here; its figures, from
the same protocol, are quoted in the table header of docs/hybrid.md.

Run: ``python benchmarks/bench_sdss.py`` (about 25 minutes; the hybrid planner's rows take
almost all of it) or ``--quick`` (37 and 127, two seeds); ``--planners lattice`` for one
planner. Writes ``benchmarks/results/sdss.md`` (``--out`` elsewhere). ``--spec PAPER --sizes 7
19`` runs the same protocol on other robots and planes.
"""

from __future__ import annotations

import argparse
import functools
import itertools
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import date
from pathlib import Path
from typing import Any

import numpy as np
import shapely

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from assignment import Assignment  # noqa: E402
from models import Targets, hex_focal_plane  # noqa: E402
from models.acceleration import max_acceleration  # noqa: E402
from models.geometry import (  # noqa: E402
    PRESETS,
    arm_polygons,
    collides,
    forward_kinematics,
    move_seconds,
)
from models.hybrid import simulate  # noqa: E402
from models.lattice import plan_lattice  # noqa: E402
from models.plans import replay_plan  # noqa: E402

LAYOUTS = {"hex 37": 37, "hex 127": 127, "hex 547": 547, "500 robots": 500}


@dataclass
class Outcome:
    """What a planner gives the table: who got there, the plan's length, collisions by the
    planner's own continuous-time count (the lattice plan's by replay_plan) and frames."""

    reached: np.ndarray
    plan_s: float
    collisions: int
    trajectory: np.ndarray | None
    bound_s: float      # the lower bound on the plan: the slowest solo move


def _hybrid(**options: Any) -> Callable:
    def run(plane, assignment, poses, seed, t_max, record):
        result = simulate(plane, assignment, direction="reverse", t_max=t_max, seed=seed,
                          record=record, **options)
        bound = float(move_seconds(plane.spec, plane.home_poses, poses).max())
        return result, lambda: Outcome(result.converged, result.time_s, result.collisions,
                                       result.trajectory, bound)
    return run


def _lattice(plane, assignment, poses, seed, t_max, record, simplify=False,
             acceleration=False):
    plan = plan_lattice(plane, poses, t_max=t_max, seed=seed, simplify=simplify,
                        acceleration=acceleration)

    def outcome():   # the replay is a check, outside the planner's CPU time
        replay = replay_plan(plane, plan.plan(), poses)
        return Outcome(plan.reached, plan.duration_s, len(replay.collisions), plan.trajectory,
                       plan.lower_bound_s)
    return plan, outcome


PLANNERS: dict[str, Callable] = {
    "fold, zone 3 mm (default)": _hybrid(),
    "line, zone 1 mm": _hybrid(approach="line", zone_mm=1.0),
    "lattice": _lattice,
    "lattice simplified": functools.partial(_lattice, simplify=True),
    "lattice, accel": functools.partial(_lattice, acceleration=True),
    "lattice simplified, accel": functools.partial(_lattice, simplify=True, acceleration=True),
}
"""The planners compared: the reverse hybrid planner's defaults, its straight joint line
with a narrow priority zone (``fibersct hybrid --approach line --zone-mm 1``), and the
lattice planner (:func:`models.lattice.plan_lattice`), as it plans and with its paths
simplified (``simplify=True``), each speed-limited (joints change speed at once, as the
field planners and kaiju's plans do) and retimed within the spec's acceleration limits
(``accel``; retimed, not simplified, is what ``simulate`` and the CLI use). Each returns its
result and a function giving the :class:`Outcome` (called after the CPU time is taken)."""
MAX_DRAWS = 200   # redraws of one robot's pose before the field is given up


def collision_free_poses(plane, rng) -> np.ndarray:
    """Random poses, robots in collision drawn again until none are."""
    spec = plane.spec
    n = plane.n_positioners
    limits = np.array([spec.alpha_limits_deg, spec.beta_limits_deg])   # one spec, no offsets
    low, high = np.tile(limits[:, 0], (n, 1)), np.tile(limits[:, 1], (n, 1))
    poses = rng.uniform(low, high)
    pairs = plane.neighbours
    for _ in range(MAX_DRAWS):
        hit = collides(spec, plane.centers[pairs[:, 0]], poses[pairs[:, 0]],
                       plane.centers[pairs[:, 1]], poses[pairs[:, 1]])
        if not hit.any():
            return poses
        again = np.unique(pairs[hit].ravel())
        again = again[rng.permutation(again.size)[:max(1, again.size // 2)]]
        poses[again] = rng.uniform(low[again], high[again])
    raise RuntimeError(f"no collision-free poses for {n} robots in {MAX_DRAWS} rounds")


def field_of(plane, poses) -> tuple[Targets, Assignment]:
    _, ferrule = forward_kinematics(plane.spec, plane.centers, poses[:, 0], poses[:, 1])
    targets = Targets(ferrule)
    parity = np.where(np.sin(np.radians(poses[:, 1])) >= 0, 1, -1)
    pairs = [(p, p) for p in range(plane.n_positioners)]
    return targets, Assignment.from_pairs(plane, targets, pairs, parity=parity,
                                          method="random poses")


def polygon_hits(plane, trajectory) -> int:
    """Frames and midpoints at which the colliding arms' polygons (grown by the buffer) of
    neighbours intersect."""
    spec, pairs = plane.spec, plane.neighbours
    everything = np.concatenate([trajectory, (trajectory[1:] + trajectory[:-1]) / 2])
    hits = 0
    for frame in everything:
        arms = arm_polygons(spec, plane.centers, frame[:, 0], frame[:, 1], spec.safety_mm)
        shapes = shapely.union_all(arms[:, list(spec.colliding_arms)], axis=1)
        hits += int(shapely.intersects(shapes[pairs[:, 0]], shapes[pairs[:, 1]]).any())
    return hits


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--t-max", type=float, default=30.0)
    parser.add_argument("--polygons", action="store_true")
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--planners", nargs="+", choices=list(PLANNERS), metavar="PLANNER",
                        help=f"planners to run (default all: {', '.join(PLANNERS)})")
    parser.add_argument("--spec", choices=["SDSS_V", "PAPER"], default="SDSS_V",
                        help="the robots (default SDSS_V: the kaiju comparison; MOONS "
                             "collides by zones, not the capsules the polygons check)")
    parser.add_argument("--sizes", type=int, nargs="+", metavar="N",
                        help="hexagonal planes of these sizes instead of the layouts")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "sdss.md"))
    args = parser.parse_args(argv)
    spec = PRESETS[args.spec]
    layouts = {k: v for k, v in LAYOUTS.items() if v <= 127} if args.quick else LAYOUTS
    if args.sizes:
        layouts = {f"hex {n}": n for n in args.sizes}
    seeds = 2 if args.quick else args.seeds
    lines = [f"Machine: {platform.machine()}, Python {platform.python_version()}, numpy "
             f"{np.__version__}; {date.today()}; {args.spec}, {seeds} seeds", "",
             "| layout | planner | reached | runs complete | CPU s median (min–max) | plan s "
             "median (min–max) | lower bound s median | peak accel °/s² | collisions "
             "(continuous time) | collisions (polygons) |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    chosen = {k: v for k, v in PLANNERS.items() if not args.planners or k in args.planners}
    for (name, n), (label, planner) in itertools.product(layouts.items(), chosen.items()):
        plane = hex_focal_plane(n, spec)
        reached = complete = collisions = 0
        short = n <= 127 or label.startswith("lattice")   # the lattice's plans last seconds
        polygons: int | str = 0 if args.polygons and short else "not run"
        cpu, plan, bound, peak = [], [], [], []
        for seed in range(seeds):
            poses = collision_free_poses(plane, np.random.default_rng(seed))
            _, assignment = field_of(plane, poses)
            started = time.process_time()
            _, outcome = planner(plane, assignment, poses, seed, args.t_max,
                                 polygons != "not run")
            cpu.append(time.process_time() - started)
            result = outcome()
            plan.append(result.plan_s)
            bound.append(result.bound_s)
            if result.trajectory is not None:
                peak.append(float(max_acceleration(result.trajectory, spec.dt_s).max()))
            got = int(np.count_nonzero(result.reached))
            reached += got
            complete += got == n
            collisions += result.collisions
            if isinstance(polygons, int) and result.trajectory is not None:
                polygons += polygon_hits(plane, result.trajectory)
        lines.append(f"| {name} | {label} | {reached}/{n * seeds} | {complete}/{seeds} | "
                     f"{_spread(cpu)} | {_spread(plan)} | {np.median(bound):.2f} | "
                     f"{max(peak) if peak else float('nan'):.0f} | {collisions} | {polygons} |")
        print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    Path(args.out).write_text(text)
    print(text)
    return 0


def _spread(values) -> str:
    return f"{np.median(values):.2f} ({min(values):.2f}–{max(values):.2f})"


if __name__ == "__main__":
    sys.exit(main())
