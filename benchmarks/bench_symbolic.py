"""Symbolic coordination supervisors of fully assigned hexagonal planes, beside the explicit
engine.

For each plane size, resolution, model, seed and variable order: every positioner gets a
random target with no two final poses colliding (``assignment.scenarios.fully_assigned``),
and the coordination supervisor is synthesized per conflict component by the symbolic engine
(``engine="symbolic"``, BDDs through ``dd.cudd``) and, where it can, by the explicit engine
(``engine="explicit"``). By default the coordination supervisor first checks every
conflicting pair alone (``pair_check``); ``--no-pair-check`` measures the engines on the
whole fixpoint instead. A row reports the status, log10 of
the exact state count, the BDD nodes of the largest component's supervisor, the synthesis
seconds (collision geometry apart), the whole run's seconds and its peak memory. Every case
runs in a child process with a time budget, so that one slow case cannot stop the table.

Run: ``python benchmarks/bench_symbolic.py`` (the table in docs/symbolic.md; tens of
minutes) or ``--quick``.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from assignment.scenarios import fully_assigned  # noqa: E402
from benchmarks.peer import peak_added  # noqa: E402
from models import hex_focal_plane  # noqa: E402
from models.automata import one_phase_abstraction, positioner_automaton  # noqa: E402
from models.collisions import collision_mask  # noqa: E402
from models.coordination import coordination_supervisor  # noqa: E402
from supervisor.ordering import breadth_first_graph_order  # noqa: E402
from supervisor.symbolic import symbolic_supcon  # noqa: E402


def run_one_phase(case: dict) -> dict:
    """The one-phase variant: waypoint graphs, collisions tested at waypoint pairs only,
    synthesized symbolically as one problem (conflict parts contiguous in the order)."""
    plane = hex_focal_plane(case["n"])
    _, assignment = fully_assigned(plane, seed=case["seed"])

    def work():
        automata = [positioner_automaton(plane, i, assignment.poses[i], case["resolution"])
                    for i in range(case["n"])]
        plants = [one_phase_abstraction(a) for a in automata]
        exclusions = []
        for i, j in plane.neighbours.tolist():
            w_i, w_j = automata[i].waypoints.shape[0], automata[j].waypoints.shape[0]
            mask = collision_mask(automata[i], automata[j])[:w_i, :w_j]
            if mask.any():
                exclusions.append((i, j, mask))
        order = breadth_first_graph_order(range(case["n"]), [(i, j) for i, j, _ in exclusions])
        started = time.perf_counter()
        sup = symbolic_supcon(plants, [], order=order, exclusions=exclusions)
        return sup, time.perf_counter() - started

    (sup, synthesis), seconds, mib = peak_added(work)
    return dict(case, status="ok" if sup.n_states else "empty",
                log10_states=math.log10(sup.n_states) if sup.n_states else None,
                states=str(sup.n_states), components=1, largest=case["n"], nodes=sup.n_nodes,
                synthesis_s=synthesis, total_s=seconds, mib=mib)


def run_case(case: dict) -> dict:
    if case.get("model") == "path1":
        return run_one_phase(case)
    plane = hex_focal_plane(case["n"])
    _, assignment = fully_assigned(plane, seed=case["seed"])
    result, seconds, mib = peak_added(lambda: coordination_supervisor(
        plane, assignment, resolution_deg=case["resolution"], model=case["model"],
        engine=case["engine"], order=case["order"], max_states=case["max_states"],
        pair_check=case["pair_check"]))
    largest = max(result.components, key=lambda c: len(c.positioners), default=None)
    return dict(case, status=result.status,
                log10_states=math.log10(result.states) if result.states else None,
                states=str(result.states), components=len(result.components),
                largest=len(largest.positioners) if largest else 0,
                nodes=max((c.nodes for c in result.components), default=0),
                synthesis_s=result.seconds["synthesis"], total_s=seconds, mib=mib)


def run_with_budget(case: dict, budget: float) -> dict:
    try:
        child = subprocess.run([sys.executable, __file__, "--case", json.dumps(case)],
                               capture_output=True, text=True, timeout=budget)
    except subprocess.TimeoutExpired:
        return dict(case, status=f"over {budget:.0f} s")
    if child.returncode != 0:
        return dict(case, status="failed: " + (child.stderr.strip().splitlines() or ["?"])[-1])
    return json.loads(child.stdout.strip().splitlines()[-1])


HEADER = ("| n | model | res ° | seed | engine | order | status | log10 states | components "
          "(largest) | BDD nodes | synthesis s | total s | peak MiB |\n"
          "|---:|---|---:|---:|---|---|---|---:|---|---:|---:|---:|---:|")


def format_row(r: dict) -> str:
    if "log10_states" not in r:
        return (f"| {r['n']} | {r['model']} | {r['resolution']:g} | {r['seed']} | "
                f"{r['engine']} | {r['order']} | {r['status']} | | | | | | |")
    log = "—" if r["log10_states"] is None else f"{r['log10_states']:.1f}"
    nodes = f"{r['nodes']:,}" if r["engine"] == "symbolic" else "—"
    return (f"| {r['n']} | {r['model']} | {r['resolution']:g} | {r['seed']} | {r['engine']} | "
            f"{r['order']} | {r['status']} | {log} | {r['components']} ({r['largest']}) | "
            f"{nodes} | {r['synthesis_s']:.2f} | {r['total_s']:.2f} | {r['mib']:.0f} |")


def read_table(path) -> list[dict]:
    """Rows of a table this script printed (saved in benchmarks/results/)."""
    rows = []
    for line in Path(path).read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 13 or not cells[0].isdigit():
            continue
        rows.append(dict(n=int(cells[0]), model=cells[1], engine=cells[4], order=cells[5],
                         status=cells[6],
                         log10=float(cells[7]) if cells[7] not in ("", "—") else None,
                         nodes=int(cells[9].replace(",", "")) if cells[9] not in ("", "—")
                         else None,
                         synthesis=float(cells[10]) if cells[10] else None))
    return rows


def plot(tables: list[str], path: str) -> None:
    """Synthesis seconds (left) and, where a supervisor exists, log10 states and BDD nodes
    (right) against the positioners, one series per table × engine × order."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    for t, table in enumerate(tables):
        rows = read_table(table)
        label = Path(table).stem.replace("symbolic_", "").replace("_", " ")
        for k, key in enumerate(sorted({(r["engine"], r["order"], r["model"]) for r in rows})):
            mine = [r for r in rows if (r["engine"], r["order"], r["model"]) == key]
            done = [r for r in mine if r["synthesis"] is not None]
            over = [r for r in mine if r["synthesis"] is None]
            name = f"{label}: {key[2]} {key[0]}" + (f" {key[1]}" if key[1] != "—" else "")
            style = dict(color=plt.cm.tab20((3 * t + k) % 20))
            left.scatter([r["n"] for r in done], [r["synthesis"] for r in done], s=14,
                         label=name, **style)
            if over:
                left.scatter([r["n"] for r in over], [240.0] * len(over), marker="^", s=30,
                             **style)
            ok = [r for r in mine if r["log10"] is not None]
            if ok:
                right.scatter([r["n"] for r in ok], [r["log10"] for r in ok], marker="o",
                              **style)
                right.scatter([r["n"] for r in ok if r["nodes"]],
                              [math.log10(r["nodes"]) for r in ok if r["nodes"]], marker="x",
                              **style)
    left.set_yscale("log")
    left.set_xlabel("positioners (fully assigned plane)")
    left.set_ylabel("synthesis seconds (▲: over the budget)")
    left.legend(fontsize=6)
    left.grid(alpha=0.3)
    right.set_xlabel("positioners")
    right.set_ylabel("log10 states (o), log10 BDD nodes (x)")
    right.set_title("supervisors that exist", fontsize=8)
    right.grid(alpha=0.3)
    right.set_xlim(left.get_xlim())
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--case", help=argparse.SUPPRESS)
    parser.add_argument("--plot", nargs="+", metavar="TABLE.md",
                        help="instead of running: plot saved tables (benchmarks/results/) "
                             "into docs/symbolic.png")
    parser.add_argument("--sizes", type=int, nargs="+", default=[7, 19, 37, 61, 91])
    parser.add_argument("--resolutions", type=float, nargs="+", default=[15.0, 30.0])
    parser.add_argument("--models", nargs="+", default=["path"],
                        choices=["path", "path1", "grid"],
                        help="path: the two-phase path model; path1: its one-phase "
                             "abstraction (symbolic, whole plane, conflict-graph order); grid")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--orders", nargs="+", default=["rcm", "bfs"],
                        choices=["width", "rcm", "bfs", "index"])
    parser.add_argument("--explicit-up-to", type=int, default=19,
                        help="also run the explicit engine on planes up to this size")
    parser.add_argument("--budget", type=float, default=600.0,
                        help="seconds per case (default 600)")
    parser.add_argument("--no-pair-check", action="store_true",
                        help="synthesize every component even when a pair alone blocks")
    parser.add_argument("--quick", action="store_true", help="7 and 19 positioners, one seed")
    args = parser.parse_args(argv)
    if args.case:
        print(json.dumps(run_case(json.loads(args.case))))
        return 0
    if args.plot:
        target = Path(__file__).resolve().parents[1] / "docs" / "symbolic.png"
        plot(args.plot, str(target))
        print(f"wrote {target}")
        return 0
    if args.quick:
        args.sizes, args.seeds, args.budget = [7, 19], 1, 120.0
    print(HEADER, flush=True)
    for n in args.sizes:
        for model in args.models:
            for resolution in args.resolutions:
                for seed in range(args.seeds):
                    runs = [("symbolic", order) for order in args.orders]
                    if model == "path1":
                        runs = [("symbolic", "bfs")]
                    elif n <= args.explicit_up_to:
                        runs.append(("explicit", "—"))
                    for engine, order in runs:
                        case = dict(n=n, model=model, resolution=resolution, seed=seed,
                                    engine=engine, order=order if order != "—" else "bfs",
                                    max_states=20_000_000,
                                    pair_check=not args.no_pair_check)
                        row = run_with_budget(case, args.budget)
                        row["order"] = order
                        print(format_row(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
