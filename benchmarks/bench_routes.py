"""The route model against the path model on clear, fully assigned planes; plans from both.

For each size and seed: every positioner gets a random target with no two final poses
colliding (``assignment.scenarios.fully_assigned``), and for each positioner model (``path``:
one joint line; ``routes``: the line, alpha first, beta first; ``routes+planned``: those,
and the reverse planner's path for the positioners of a pair that blocks on them) the
coordination supervisor is
synthesized (``engine="auto"``, pair check on) in a child process with a wall-time budget.
A row has the status (``nonempty``: a component passed the node or time limit, and the
witness search found a complete coordination of it), the exact states, the seconds (the
whole call: every pass of the planned routes, the planner, the masks, the checks, the
count; ``last_pass_s`` in the jsonl: the last pass; ``component s``: the last pass's
component syntheses alone), the
child's peak resident memory (``peak MiB``: the synthesis and its plan; for a child killed
at the budget, its peak until then), the blocking pair when empty, and for a supervisor its
concurrent plan (``result.plan()``, in the same child within the same budget): duration,
the longest solo move (the lower bound), their ratio, the sequential duration and the
collisions of its continuous replay.
Beside them, the reverse hybrid planner on the same plane: how many it brings to their
targets and its plan length. Each row also records ``reference_s``, the machine's speed
just before the case (:mod:`benchmarks.calibration`), and the summary gives its median.

Run: ``python benchmarks/bench_routes.py --sizes 7 --seeds 20 --budget 60`` (about 15
minutes here, with another benchmark on the second core) or ``--sizes 19 --seeds 5 --budget
300`` (about half an hour for two models); ``--models routes`` runs only the models named;
``--max-nodes N`` sets the symbolic engine's node limit (recorded in each jsonl row);
``--markdown FILE`` saves the table and summary.
"""

from __future__ import annotations

import argparse
import inspect
import json
import platform
import statistics
import sys
import time
from datetime import date
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from assignment.scenarios import fully_assigned  # noqa: E402
from benchmarks.calibration import reference_seconds  # noqa: E402
from benchmarks.child import stages_in_child  # noqa: E402
from models import hex_focal_plane  # noqa: E402
from models.coordination import SUPERVISED, coordination_supervisor  # noqa: E402
from models.hybrid import simulate  # noqa: E402
from models.plans import replay_plan  # noqa: E402

MODELS = ("path", "routes", "routes+planned")
"""``routes+planned``: the routes model with ``routes="planned"`` (the reverse planner's
path as a route more for the positioners of pairs that block on the default routes)."""

MAX_NODES = inspect.signature(coordination_supervisor).parameters["max_nodes"].default
"""The default of ``--max-nodes``: ``coordination_supervisor``'s own node limit."""


def _case(n: int, seed: int, model: str, resolution: float, max_nodes: int,
          max_seconds: float | None = None):
    """The synthesis row, then (for a supervisor) its plan's and replay's row."""
    plane = hex_focal_plane(n)
    _, a = fully_assigned(plane, seed=seed)
    started = time.perf_counter()
    planned = model == "routes+planned"
    result = coordination_supervisor(plane, a, resolution_deg=resolution,
                                     model="routes" if planned else model, engine="auto",
                                     routes="planned" if planned else None,
                                     max_nodes=max_nodes, max_seconds=max_seconds)
    yield dict(status=result.status, states=result.states,
               seconds=time.perf_counter() - started, reason=result.reason,
               last_pass_s=sum(result.seconds.values()),
               components_s=sum(c.seconds for c in result.components))
    if result.status in SUPERVISED:
        timed = result.plan()
        replay = replay_plan(plane, timed, a.poses)
        yield dict(duration=timed.duration_s, bound=timed.lower_bound_s, ratio=timed.ratio,
                   sequential=timed.sequential_s, collisions=len(replay.collisions),
                   at_target=replay.at_target)


def run_case(n, seed, model, resolution, budget, max_nodes=MAX_NODES, max_seconds=None
             ) -> dict:
    """The synthesis, then for a supervisor its plan and replay, in one child within the
    budget (a plan that overruns leaves the synthesis row)."""
    started = time.perf_counter()
    run = stages_in_child(_case, n, seed, model, resolution, max_nodes, max_seconds,
                          budget_s=budget)
    rows, seconds = run.items, time.perf_counter() - started
    if not rows and seconds >= budget:
        return dict(status="timeout", states=0, seconds=seconds, peak_mib=run.peak_mib,
                    reason=f"over the {budget:g} s budget")
    if not rows:
        return dict(status="failed", states=0, seconds=seconds, peak_mib=run.peak_mib,
                    reason="no result")
    row = dict(rows[0], peak_mib=run.peak_mib)
    if row["status"] in SUPERVISED and len(rows) == 1:
        row["reason"] = f"synthesis and plan over the {budget:g} s budget"
    for more in rows[1:]:
        row.update(more)
    return row


def hybrid_row(n, seed) -> dict:
    plane = hex_focal_plane(n)
    _, a = fully_assigned(plane, seed=seed)
    result = simulate(plane, a, t_max=30.0, seed=seed, direction="reverse")
    return dict(converged=int(np.count_nonzero(result.converged)), assigned=a.n_assigned,
                plan_s=result.time_s, collisions=result.collisions)


def _hybrid_summary(runs: list[dict], n: int) -> str:
    plan = statistics.median(h["plan_s"] for h in runs)
    return (f"{n} positioners: complete in {sum(h['converged'] == h['n'] for h in runs)} of "
            f"{len(runs)}, plan {plan:.2f} s median, collisions "
            f"{sum(h['collisions'] for h in runs)}")


def _spread(values: list[float]) -> str:
    """The median and the 10th–90th percentiles, in seconds."""
    if not values:
        return "—"
    p10, p50, p90 = np.percentile(values, [10, 50, 90])
    return f"{p50:.1f} ({p10:.1f}–{p90:.1f})"


def _finished(path: Path | None) -> dict:
    """The cases a ``--jsonl`` file holds, by ``(n, seed, model)`` (``"hybrid"`` for the
    reverse planner's row)."""
    if path is None or not path.exists():
        return {}
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return {(r["n"], r["seed"], r["model"]): r for r in rows}


def _saved(path: Path | None, row: dict) -> dict:
    if path is not None:
        with path.open("a") as out:
            out.write(json.dumps(row, default=lambda value: value.item()) + "\n")
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[7])
    parser.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 (default 10)")
    parser.add_argument("--seed-list", type=int, nargs="+", metavar="SEED",
                        help="these seeds instead of 0..N-1")
    parser.add_argument("--resolution", type=float, default=15.0)
    parser.add_argument("--max-nodes", type=int, default=MAX_NODES,
                        help="the symbolic engine's node limit per component (default: "
                             f"coordination_supervisor's, {MAX_NODES:,})")
    parser.add_argument("--max-seconds", type=float,
                        help="the symbolic engine's wall-time limit per component (default: "
                             "none); past it, or past the node limit, the witness search "
                             "answers (status nonempty) or the row is over_limit")
    parser.add_argument("--budget", type=float, default=120.0,
                        help="wall seconds per case: the synthesis, then its plan (default 120)")
    parser.add_argument("--models", nargs="+", choices=MODELS, default=list(MODELS),
                        help="the positioner models to run (default: all three)")
    parser.add_argument("--markdown", type=Path)
    parser.add_argument("--jsonl", type=Path,
                        help="append each finished case here, and skip the cases it holds "
                             "(a run that stopped resumes)")
    parser.add_argument("--rerun", nargs="+", default=[], metavar="STATUS",
                        choices=("ok", "empty", "timeout", "over_limit", "failed",
                                 "nonempty"),
                        help="run again the cases --jsonl holds with one of these statuses "
                             "(the new row is appended and replaces the old)")
    args = parser.parse_args(argv)
    header = (f"Machine: {platform.machine()}, Python {platform.python_version()}; "
              f"{date.today()}; {args.resolution:g}°, budget {args.budget:g} s per case, "
              f"node limit {args.max_nodes:,}")
    lines = [header, "", "| n | seed | model | status | states | seconds | component s | "
             "peak MiB | plan s | bound s | ratio | sequential s | replay collisions | reason |",
             "|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    print("\n".join(lines), flush=True)
    done = _finished(args.jsonl)
    rows, hybrid = [], []
    for n in args.sizes:
        for seed in args.seed_list or range(args.seeds):
            h = done.get((n, seed, "hybrid")) or _saved(args.jsonl, dict(
                n=n, seed=seed, model="hybrid", **hybrid_row(n, seed)))
            hybrid.append(h)
            for model in args.models:
                r = done.get((n, seed, model))
                if r is None or r["status"] in args.rerun:
                    r = _saved(args.jsonl, dict(
                        n=n, seed=seed, model=model, max_nodes=args.max_nodes,
                        max_seconds=args.max_seconds, reference_s=reference_seconds(),
                        **run_case(n, seed, model, args.resolution, args.budget,
                                   args.max_nodes, args.max_seconds)))
                rows.append(dict(r, hybrid_complete=h["converged"] == h["assigned"]))
                cells = [f"{r['components_s']:.1f}" if "components_s" in r else "—",
                         f"{r['peak_mib']:.0f}" if r.get("peak_mib") is not None else "—"]
                cells += [f"{r[k]:.2f}" if k in r else "—" for k in
                          ("duration", "bound", "ratio", "sequential")]
                lines.append(f"| {n} | {seed} | {model} | {r['status']} | "
                             f"{float(r['states']):.3g} | {r['seconds']:.1f} | "
                             + " | ".join(cells) + f" | {r.get('collisions', '—')} | "
                             f"{r['reason'][:80]} |")
                print(lines[-1], flush=True)
    lines += ["", "| n | model | seeds | ok | non-empty, size unknown | empty | "
              "timeout or over limit | seconds median (p10–p90) | "
              "ok: seconds median (p10–p90) | peak MiB (range) | plan ratio median (range) | "
              "a supervisor where the reverse planner completes |",
              "|---:|---|---:|---:|---:|---:|---:|---|---|---|---|---|"]
    for n in args.sizes:
        for model in args.models:
            mine = [r for r in rows if r["n"] == n and r["model"] == model]
            ok = [r for r in mine if r["status"] == "ok"]
            ratios = [r["ratio"] for r in mine   # (a plan may overrun)
                      if r["status"] in SUPERVISED and "ratio" in r]
            complete = [r for r in mine if r["hybrid_complete"]]
            ratio = (f"{statistics.median(ratios):.2f} ({min(ratios):.2f}–{max(ratios):.2f})"
                     if ratios else "—")
            peaks = [r["peak_mib"] for r in mine if r.get("peak_mib") is not None]
            lines.append(f"| {n} | {model} | {len(mine)} | {len(ok)} | "
                         f"{sum(r['status'] == 'nonempty' for r in mine)} | "
                         f"{sum(r['status'] == 'empty' for r in mine)} | "
                         f"{sum(r['status'] in ('timeout', 'over_limit') for r in mine)} | "
                         f"{_spread([r['seconds'] for r in mine])} | "
                         f"{_spread([r['seconds'] for r in ok])} | "
                         f"{f'{min(peaks):.0f}–{max(peaks):.0f}' if peaks else '—'} | {ratio} | "
                         f"{sum(r['status'] in SUPERVISED for r in complete)} of "
                         f"{len(complete)} |")
    references = [r["reference_s"] for r in rows if "reference_s" in r]
    if references:
        lines += ["", f"Machine speed (benchmarks.calibration, the reference case's seconds "
                      f"before each case): median {statistics.median(references):.2f} s, "
                      f"{min(references):.2f}–{max(references):.2f} s, {len(references)} of "
                      f"{len(rows)} rows"]
    lines.append("")
    lines.append("Reverse hybrid planner on the same planes: "
                 + "; ".join(_hybrid_summary([h for h in hybrid if h["n"] == n], n)
                             for n in args.sizes))
    print("\n".join(lines[-(len(args.sizes) * len(args.models) + 4):]))
    if args.markdown:
        args.markdown.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
