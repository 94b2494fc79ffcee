"""Every target assigner on hexagonal planes of k positioners with n = k random targets.

For each size and method: the median wall time of several runs (the reachability table is
built once per field and timed on its own row), and the assignment's metrics — completeness,
priority-weighted completeness relative to ``matching`` (the optimum, the bound every greedy
method is measured against), positioners used, mean ferrule travel, spread and final-pose
collisions. The growth of each method's time with n is fitted as ``time ∝ n^b`` over the
sizes run (least squares on the logarithms) and printed below the table.

Run: ``python benchmarks/bench_assign.py`` (n = k = 100, 500, 1000, 5000; a few minutes here)
or ``python benchmarks/bench_assign.py --quick``.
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

from assignment import ASSIGNERS, assign, assignment_metrics  # noqa: E402
from models import hex_focal_plane, random_targets  # noqa: E402

VARIANTS = {name: (name, {}) for name in ASSIGNERS}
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
    args = parser.parse_args(argv)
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


if __name__ == "__main__":
    sys.exit(main())
