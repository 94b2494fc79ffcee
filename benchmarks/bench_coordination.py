"""Coordination supervisors of fully assigned hexagonal patches, against libFAUDES.

For each patch size, waypoint resolution and seed: every positioner gets a random target with
no two final poses colliding (``assignment.scenarios.fully_assigned``), the coordination
supervisor is synthesized per conflict component, and the row reports the status, the
components, the whole plane's exact supervisor size, the seconds of geometry (automata and
their collision geometry), specs (collision tests and spec automata) and synthesis, and the
peak memory the run added (Linux ``VmHWM``) per supervisor transition. The largest component
is also synthesized by libFAUDES (``Parallel`` of the automata and of the specs, then
``SupCon``) in the same process when its product is small enough, for the ratio.

``--largest`` instead synthesizes whole patches as one component (all automata and all pair
exclusions at once, at one resolution) for growing sizes, to find the largest explicit supervisor
this machine builds within a time and a memory budget.

Run: ``python benchmarks/bench_coordination.py`` (sizes 2–12, 10/15/20°, 3 seeds; a few
minutes) or ``--quick``; ``python benchmarks/bench_coordination.py --largest``.
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import sys
from datetime import date
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from assignment.scenarios import fully_assigned  # noqa: E402
from benchmarks.peer import (  # noqa: E402
    faudes,
    faudes_sync,
    peak_added,
    to_faudes,  # noqa: E402
)
from benchmarks.peer import faudes_supcon as _faudes_supcon
from models import hex_focal_plane  # noqa: E402
from models.automata import positioner_automaton  # noqa: E402
from models.collisions import collision_mask, collision_spec  # noqa: E402
from models.coordination import coordination_supervisor  # noqa: E402
from supervisor import StateLimitError, supcon  # noqa: E402


def faudes_supcon(plants, specs):
    """libFAUDES on a component: ``Parallel`` of the automata, of the specs, ``SupCon``."""
    return _faudes_supcon(faudes_sync([to_faudes(p) for p in plants]),
                          faudes_sync([to_faudes(s) for s in specs]))


def component_inputs(plane, result, positioners):
    automata = result.automata
    plants = [automata[i].automaton for i in positioners]
    specs = []
    for x, i in enumerate(positioners):
        for j in positioners[x + 1:]:
            mask = collision_mask(automata[i], automata[j])
            if mask.any():
                specs.append(collision_spec(plane, i, j, automata[i], automata[j], mask))
    return plants, specs


HEADER = ("| n | res ° | seed | status | components (largest) | largest: states | plane states "
          "| geometry s | specs s | synthesis s | total s | libFAUDES s (ratio) | peak MiB "
          "| B / transition |\n"
          "|---:|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")


def run_patches(args):
    rows = []
    for n in args.sizes:
        plane = hex_focal_plane(n)
        for resolution in args.resolutions:
            for seed in range(args.seeds):
                field, assignment = fully_assigned(plane, seed=seed)
                result, seconds, mib = peak_added(lambda: coordination_supervisor(
                    plane, assignment, resolution_deg=resolution, max_states=args.max_states))
                components = result.components
                largest = max(components, key=lambda c: c.plant_states, default=None)
                peer = None
                if (faudes is not None and not args.no_peer and result.status == "ok"
                        and largest is not None and len(largest.positioners) > 1
                        and largest.plant_states <= args.peer_limit):
                    plants, specs = component_inputs(plane, result, list(largest.positioners))
                    theirs, peer_s, _ = peak_added(lambda: faudes_supcon(plants, specs))
                    if theirs.Size() != largest.states:
                        raise SystemExit(f"MISMATCH n={n} res={resolution} seed={seed}: ours "
                                         f"{largest.states}, libFAUDES {theirs.Size()}")
                    peer = (peer_s, largest.seconds)
                transitions = sum(c.transitions for c in components)
                row = dict(n=n, resolution=resolution, seed=seed, status=result.status,
                           components=len(components),
                           largest_size=len(largest.positioners) if largest else 0,
                           largest_states=largest.states if largest else 0,
                           plane_states=result.states, seconds=seconds, mib=mib,
                           bytes_per_transition=(mib * 2 ** 20 / transitions
                                                 if transitions else float("nan")),
                           peer=peer, **{f"{k}_s": v for k, v in result.seconds.items()})
                rows.append(row)
                print(format_row(row), flush=True)
    return rows


def format_row(row):
    plane = f"{row['plane_states']:.3g}" if row["plane_states"] else "0"
    peer = "—"
    if row["peer"] is not None:
        peer_s, ours_s = row["peer"]
        peer = f"{peer_s:.3f} ({peer_s / max(ours_s, 1e-9):.1f}×)"
    bpt = f"{row['bytes_per_transition']:.0f}" if (
        row["status"] == "ok" and math.isfinite(row["bytes_per_transition"])) else "—"
    return (f"| {row['n']} | {row['resolution']:g} | {row['seed']} | {row['status']} | "
            f"{row['components']} ({row['largest_size']}) | {row['largest_states']:,} | "
            f"{plane} | {row['geometry_s']:.2f} | {row['specs_s']:.2f} | "
            f"{row['synthesis_s']:.2f} | {row['seconds']:.2f} | {peer} | {row['mib']:.0f} | "
            f"{bpt} |")


def run_largest(args):
    """Whole patches as one component, growing n, until the time or memory budget."""
    print("| n | res ° | seed | states | transitions | seconds | peak MiB | B / transition |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n in args.sizes:
        plane = hex_focal_plane(n)
        field, assignment = fully_assigned(plane, seed=args.seed)
        resolution = args.resolutions[0]
        automata = [positioner_automaton(plane, i, assignment.poses[i], resolution)
                    for i in range(n)]
        plants = [a.automaton for a in automata]
        exclusions = []
        for i, j in plane.neighbours.tolist():
            mask = collision_mask(automata[i], automata[j])
            if mask.any():
                exclusions.append((i, j, mask))
        try:
            sup, seconds, mib = peak_added(lambda: supcon(plants, [], exclusions=exclusions,
                                                          max_states=args.max_states))
        except StateLimitError as error:
            print(f"| {n} | {resolution:g} | {args.seed} | over {args.max_states:,} "
                  f"({error}) | | | | |", flush=True)
            break
        bpt = mib * 2 ** 20 / max(sup.n_transitions, 1)
        print(f"| {n} | {resolution:g} | {args.seed} | {sup.n_states:,} | "
              f"{sup.n_transitions:,} | {seconds:.2f} | {mib:.0f} | {bpt:.0f} |", flush=True)
        del sup
        if seconds > args.budget:
            break


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=None,
                        help="patch sizes (default 2..12; with --largest 3..8)")
    parser.add_argument("--resolutions", type=float, nargs="+", default=None,
                        help="waypoint resolutions in degrees (default 10 15 20; --largest 15)")
    parser.add_argument("--seeds", type=int, default=3, help="scenarios per size and resolution")
    parser.add_argument("--seed", type=int, default=1, help="the scenario of --largest")
    parser.add_argument("--max-states", type=int, default=20_000_000,
                        help="per component (a component past it is over_limit)")
    parser.add_argument("--peer-limit", type=int, default=200_000,
                        help="run libFAUDES on components whose plant product is at most this")
    parser.add_argument("--no-peer", action="store_true")
    parser.add_argument("--largest", action="store_true",
                        help="whole patches as one component, growing, within --budget")
    parser.add_argument("--budget", type=float, default=600.0,
                        help="--largest stops after a run longer than this (seconds)")
    parser.add_argument("--quick", action="store_true", help="sizes 2..5, 20°, 2 seeds")
    parser.add_argument("--figure", type=Path,
                        help="only draw the schedule of one scenario (--sizes N, --seed, first "
                             "of --resolutions) into this PNG")
    args = parser.parse_args(argv)
    if args.sizes is None:
        args.sizes = ([3, 4, 5, 6, 7, 8] if args.largest else
                      [2, 3, 4, 5] if args.quick else list(range(2, 13)))
    if args.resolutions is None:
        args.resolutions = [15.0] if args.largest else [20.0] if args.quick else [10., 15., 20.]
    if args.quick:
        args.seeds = 2
    print(f"Machine: {platform.machine()}, Python {platform.python_version()}, libFAUDES "
          f"{faudes.Version() if faudes else 'absent'}; {date.today()}")
    if args.figure:
        from fibersct.plots import plot_schedule
        n = args.sizes[0]
        plane = hex_focal_plane(n)
        field, assignment = fully_assigned(plane, seed=args.seed)
        result = coordination_supervisor(plane, assignment, resolution_deg=args.resolutions[0])
        schedule = result.schedule()
        plot_schedule(plane, schedule, args.figure, instants=5, targets=field.xy,
                      title=f"{n} positioners, seed {args.seed}, {args.resolutions[0]:g}°: "
                            f"{result.states:,} supervisor states, {len(schedule)} events")
        print(f"{args.figure}: {result.status}, {result.states:,} states, {len(schedule)} "
              "events")
        return 0
    if args.largest:
        run_largest(args)
        return 0
    print(HEADER, flush=True)
    rows = run_patches(args)
    ok = [r for r in rows if r["status"] == "ok"]
    if ok:
        print(f"\n{len(ok)} of {len(rows)} scenarios ok; median total seconds "
              f"{statistics.median(r['seconds'] for r in ok):.2f}, largest total "
              f"{max(r['seconds'] for r in ok):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
