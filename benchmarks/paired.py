"""Paired comparisons of two assigners in a study's results, scenario by scenario.

The study's summary compares medians over different sets of scenarios (for ``states``, those
where each assigner's supervisor exists). This pairs the records of the same (population,
scenario): for each population, in how many scenarios assigner A's metric is below, equal
to, or above B's, and the median difference. Scenarios where either record lacks the metric
(a ``states`` record that is not ``ok``) are counted apart.

Run: ``python benchmarks/paired.py DIR/results.jsonl --metric states --a oas --b target_based``
(``--metric`` any numeric record field: ``states``, ``coordinated``, ``converged``,
``deadlocks``, ...); ``--same coordinated`` pairs only scenarios where both assigners kept as
many positioners. Used for the paired statements of docs/reproduction.md.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from collections import defaultdict
from pathlib import Path


def paired(records, metric: str, a: str, b: str, same: str | None = None) -> list[dict]:
    """One row per population: counts of A below / equal / above B and the median A − B
    (with ``same``, over the scenarios where that field is equal for A and B)."""
    values: dict = defaultdict(dict)
    for r in records:
        ok = r.get("status", "ok") == "ok" or metric not in ("states", "transitions")
        values[(r["population"], r["scenario"])][r["assigner"]] = (
            r.get(metric) if ok else None, r.get(same) if same else None)
    rows = []
    for population in sorted({p for p, _ in values}):
        below = equal = above = missing = 0
        differences = []
        for (p, _), by in values.items():
            if p != population or a not in by or b not in by:
                continue
            (x, x_same), (y, y_same) = by[a], by[b]
            if x is None or y is None or x_same != y_same:
                missing += 1
                continue
            below += x < y
            equal += x == y
            above += x > y
            differences.append(x - y)
        rows.append(dict(population=population, below=below, equal=equal, above=above,
                         missing=missing,
                         median_difference=statistics.median(differences) if differences
                         else None))
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", type=Path, help="a study's results.jsonl")
    parser.add_argument("--metric", default="states")
    parser.add_argument("--a", default="oas", help="assigner A (default oas)")
    parser.add_argument("--b", default="target_based", help="assigner B (default target_based)")
    parser.add_argument("--same", metavar="FIELD",
                        help="only scenarios where FIELD is equal for both (e.g. coordinated)")
    args = parser.parse_args(argv)
    try:
        records = [json.loads(line) for line in args.results.read_text().splitlines() if line]
    except (OSError, json.JSONDecodeError) as error:
        print(f"paired: {args.results}: {error}", file=sys.stderr)
        return 2
    print(f"| population | {args.a} below {args.b} | equal | above | not comparable | "
          f"median {args.metric} difference |\n|---:|---:|---:|---:|---:|---:|")
    for row in paired(records, args.metric, args.a, args.b, args.same):
        median = "—" if row["median_difference"] is None else f"{row['median_difference']:+g}"
        print(f"| {row['population']} | {row['below']} | {row['equal']} | {row['above']} | "
              f"{row['missing']} | {median} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
