"""Every target assigner on hexagonal planes of k positioners with n = k random targets.

For each size and method: the median wall time of several runs (the reachability table is
built once per field and timed on its own row), and the assignment's metrics — completeness,
priority-weighted completeness relative to ``matching`` (the optimum, the bound every greedy
method is measured against), positioners used, mean ferrule travel, spread and final-pose
collisions. The growth of each method's time with n is fitted as ``time ∝ n^b`` over the
sizes run (least squares on the logarithms) and printed below the table.

Run: ``python benchmarks/bench_assign.py`` (n = k = 100, 500, 1000, 5000; a few minutes here)
or ``python benchmarks/bench_assign.py --quick``.

``--clear`` compares instead what can be observed at once: per seed, the total priority and
the number of targets kept by the exact collision-aware assigner (``optimal``, with each
solver of ``--solvers``) against every other assigner followed by
``resolve_final_collisions``. Each solver run happens in a fresh process, so its wall time and
peak resident memory are its own (median and range over the seeds). For example
``--clear --sizes 487 --seeds 20`` (the issue's comparison) or ``--clear --sizes 1000
--targets-per-positioner 5 --seeds 3``; ``--field clustered`` draws clustered fields.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from datetime import date
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from assignment import (  # noqa: E402
    ASSIGNERS,
    assign,
    assignment_metrics,
    final_pose_collisions,
    resolve_final_collisions,
)
from assignment.packing import SOLVERS  # noqa: E402
from benchmarks.child import in_child  # noqa: E402
from fibersct.scenarios import FIELDS  # noqa: E402
from models import hex_focal_plane, random_targets  # noqa: E402

VARIANTS: dict[str, tuple[str, dict]] = {name: (name, {}) for name in ASSIGNERS}
VARIANTS["oas:exact"] = ("oas", {"criterion": "exact"})   # eq. MD kept incrementally, O(n·k)
VARIANTS["oas:base"] = ("oas", {"numerator": "base"})

HEADER = ("| n = k | method | seconds | assigned | completeness | weight / optimum | "
          "positioners used | mean travel mm | spread mm | final collisions (both assigned) |\n"
          "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")


def timed(function, repeats: int):
    times, result = [], None
    for _ in range(repeats):
        started = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - started)
    return statistics.median(times), result


def run(sizes, methods, repeats: int, seed: int):
    rows = []
    for n in sizes:
        plane = hex_focal_plane(n)
        field = random_targets(plane, n, seed=seed)
        t_table, table = timed(lambda: plane.reachability(field), repeats)
        rows.append(dict(n=n, method="(reachability table)", seconds=t_table, pairs=table.n_pairs))
        print(f"| {n:,} | (reachability table: {table.n_pairs:,} pairs) | {t_table:.3f} | | | | "
              "| | | |", flush=True)
        results = {}
        for method in methods:
            name, options = VARIANTS[method]
            seconds, result = timed(lambda: assign(plane, field, name, seed=seed,
                                                   reachability=table, **options), repeats)
            results[method] = (seconds, result)
        optimum = None
        if "matching" in results:
            best = results["matching"][1]
            optimum = float(field.priority[best.target_of[best.assigned]].sum())
        for method in methods:
            seconds, result = results[method]
            m = assignment_metrics(plane, field, result)
            weight = float(field.priority[result.target_of[result.assigned]].sum())
            row = dict(n=n, method=method, seconds=seconds, **m.as_dict(),
                       weight_ratio=weight / optimum if optimum else float("nan"))
            rows.append(row)
            print(format_row(row), flush=True)
    return rows


def format_row(row: dict) -> str:
    return (f"| {row['n']:,} | {row['method']} | {row['seconds']:.3f} | {row['n_assigned']:,} | "
            f"{row['completeness']:.3f} | {row['weight_ratio']:.3f} | "
            f"{row['positioners_used']:.3f} | {row['mean_travel_mm']:.2f} | "
            f"{row['spread_mm']:.2f} | {row['final_collisions']:,} "
            f"({row['final_collisions_assigned']:,}) |")


def growth(rows, method) -> float | None:
    points = [(r["n"], r["seconds"]) for r in rows if r["method"] == method and r["seconds"] > 0]
    if len(points) < 2:
        return None
    n, t = np.log([p[0] for p in points]), np.log([p[1] for p in points])
    return float(np.polyfit(n, t, 1)[0])


def _solve_in_child(n: int, per: float, field_kind: str, seed: int, solver: str) -> dict:
    """One exact assignment in this (fresh) process: its seconds, record and peak RSS."""
    import resource

    plane = hex_focal_plane(n)
    field = FIELDS[field_kind](plane, max(1, round(per * n)), seed=seed)
    table = plane.reachability(field)
    assign(hex_focal_plane(7), random_targets(hex_focal_plane(7), 14, seed=0), "optimal",
           solver=solver)                       # imports the backend outside the timing
    started = time.perf_counter()
    a = assign(plane, field, "optimal", solver=solver, reachability=table)
    seconds = time.perf_counter() - started
    return dict(seconds=seconds, key=_key(field, a), record=a.options,
                clear=final_pose_collisions(plane, a).shape[0] == 0,
                peak_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)


def _key(field, a) -> tuple[int, int]:
    return int(field.priority[a.target_of[a.assigned]].sum()), a.n_assigned


def clear_rows(sizes, pers, field_kind, seeds, solvers):
    """The clear-field comparison: one row per (size, targets per positioner, seed)."""
    others = [m for m in ASSIGNERS if m != "optimal"]
    head = ("| positioners | targets | seed | " + " | ".join(f"optimal ({s})" for s in solvers)
            + " | " + " | ".join(f"{m} + resolve" for m in others) + " | margin |")
    # margin: priority / targets of optimal minus the best repaired assigner
    lines = [head, "|" + "---:|" * (4 + len(solvers) + len(others))]
    print("\n".join(lines), flush=True)
    runs = []
    for n in sizes:
        for per in pers:
            for seed in seeds:
                plane = hex_focal_plane(n)
                field = FIELDS[field_kind](plane, max(1, round(per * n)), seed=seed)
                solved = {s: in_child(_solve_in_child, n, per, field_kind, seed, s)
                          for s in solvers}
                repaired = {m: _key(field, resolve_final_collisions(
                    plane, field, assign(plane, field, m, seed=seed), seed=seed))
                    for m in others}
                best = solved[solvers[0]]["key"]
                runner_up = max(repaired.values())
                margin = (best[0] - runner_up[0], best[1] - runner_up[1])
                runs.append(dict(n=n, per=per, seed=seed, solved=solved, repaired=repaired,
                                 margin=margin))
                cells = [f"{solved[s]['key'][0]} / {solved[s]['key'][1]}" for s in solvers]
                cells += [f"{k[0]} / {k[1]}" for k in repaired.values()]
                lines.append(f"| {n} | {len(field)} | {seed} | " + " | ".join(cells)
                             + f" | {margin[0]:+d} / {margin[1]:+d} |")
                print(lines[-1], flush=True)
    return runs, lines


def clear_summary(runs, solvers) -> str:
    """Per size and density: each solver's time, peak memory, proofs, and the margins."""
    lines = ["| positioners | targets per positioner | solver | seconds median (min–max) | "
             "peak MB median (max) | components proven | largest gap | all clear |",
             "|---:|---:|---|---|---|---:|---:|---|"]
    for n, per in sorted({(r["n"], r["per"]) for r in runs}):
        group = [r for r in runs if (r["n"], r["per"]) == (n, per)]
        for s in solvers:
            t = [r["solved"][s]["seconds"] for r in group]
            mb = [r["solved"][s]["peak_mb"] for r in group]
            proven = sum(r["solved"][s]["record"]["components_proven"] for r in group)
            parts = sum(r["solved"][s]["record"]["components"] for r in group)
            gap = max(r["solved"][s]["record"]["gap"] for r in group)
            clear = all(r["solved"][s]["clear"] for r in group)
            lines.append(f"| {n} | {per:g} | {s} | {statistics.median(t):.2f} "
                         f"({min(t):.2f}–{max(t):.2f}) | {statistics.median(mb):.0f} "
                         f"({max(mb):.0f}) | {proven} of {parts} | {gap:.4f} | {clear} |")
    lines.append("")
    for k, what in enumerate(("total priority", "targets")):
        margins = [r["margin"][k] for r in runs]
        lines.append(f"Margin in {what}, optimal ({solvers[0]}) minus the best repaired "
                     f"assigner (by priority, then targets), per seed: min {min(margins):+d}, "
                     f"median {statistics.median(margins):+g}, max {max(margins):+d}.")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=None,
                        help="numbers of positioners (= targets), default 100 500 1000 5000")
    parser.add_argument("--methods", nargs="+", default=list(VARIANTS), choices=list(VARIANTS),
                        help="assigners (oas:exact and oas:base are OAS with those options)")
    parser.add_argument("--repeats", type=int, default=3, help="runs per measurement (median)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quick", action="store_true", help="sizes 100 and 500, one run")
    parser.add_argument("--markdown", type=Path, help="also write the table to this file")
    parser.add_argument("--clear", action="store_true",
                        help="the clear-field comparison: optimal against every assigner + "
                             "resolve_final_collisions, per seed")
    parser.add_argument("--seeds", type=int, default=5,
                        help="--clear: fields per size, seeds --seed .. --seed + K - 1")
    parser.add_argument("--targets-per-positioner", type=float, nargs="+", default=[1.0],
                        metavar="X", help="--clear: field densities (default 1)")
    parser.add_argument("--field", choices=list(FIELDS), default="uniform",
                        help="--clear: uniform or clustered target fields")
    parser.add_argument("--solvers", nargs="+", choices=SOLVERS, default=list(SOLVERS),
                        help="--clear: backends of optimal (the first decides the margin)")
    args = parser.parse_args(argv)
    if args.clear:
        return _main_clear(args)
    if args.sizes is None:
        args.sizes = [100, 500] if args.quick else [100, 500, 1000, 5000]
    if args.quick:
        args.repeats = 1
    header = (f"Machine: {platform.machine()}, Python {platform.python_version()}, "
              f"numpy {np.__version__}; {date.today()}; seed {args.seed}, median of "
              f"{args.repeats} runs")
    print(header)
    print(HEADER, flush=True)
    rows = run(args.sizes, args.methods, args.repeats, args.seed)
    fits = [f"{m}: n^{b:.2f}" for m in args.methods if (b := growth(rows, m)) is not None]
    summary = "Fitted growth of the time with n = k: " + ", ".join(fits)
    print("\n" + summary)
    if args.markdown:
        lines = [header, "", HEADER] + [format_row(r) if "n_assigned" in r else
                                        f"| {r['n']:,} | (reachability table: {r['pairs']:,} "
                                        f"pairs) | {r['seconds']:.3f} | | | | | | | |"
                                        for r in rows]
        args.markdown.write_text("\n".join(lines) + "\n\n" + summary + "\n")
    return 0


def _main_clear(args) -> int:
    sizes = args.sizes or [487]
    header = (f"Machine: {platform.machine()}, Python {platform.python_version()}, numpy "
              f"{np.__version__}; {date.today()}; {args.field} fields, seeds {args.seed}.."
              f"{args.seed + args.seeds - 1}; cells: total priority / targets kept")
    print(header)
    runs, lines = clear_rows(sizes, args.targets_per_positioner, args.field,
                             range(args.seed, args.seed + args.seeds), args.solvers)
    summary = clear_summary(runs, args.solvers)
    print("\n" + summary)
    if args.markdown:
        args.markdown.write_text("\n".join([header, "", *lines, "", summary]) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
