"""The symbolic engine's default variable order against the hand order, on the two families
where the order decides: Wonham's factory chain (N machines, N − 1 one-slot buffers as specs)
and the dining philosophers (N philosophers taking the left fork, then the right; the forks
as specs).

The hand orders interleave: each buffer between the two machines it couples, each fork
before its philosopher. The default is ``supervisor.symbolic.shared_event_order``. A row:
states (exact), median seconds of ``--repeats`` runs of ``symbolic_supcon`` with each order
and their ratio. No peer: libFAUDES has no symbolic engine (its ``SupCon`` on the explicit
product of the factory chain is out of reach at N = 40: 9·10^23 states).

Run: ``python benchmarks/bench_order.py`` (factory 40, philosophers 30; about two minutes)
or ``--quick`` (20 and 15). Writes ``benchmarks/results/order.md``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.bench_core import machines_family  # noqa: E402
from benchmarks.tables import RESULTS, header, write_table  # noqa: E402
from supervisor import Automaton  # noqa: E402
from supervisor.symbolic import symbolic_supcon  # noqa: E402


def philosophers(n: int):
    """Philosopher ``i`` takes fork ``i`` (``tl``), then fork ``i + 1`` (``tr``), and puts both
    back (``rel``, uncontrollable); fork ``j`` is held by one philosopher at a time."""
    people = [Automaton.from_transitions(
        [(0, f"tl{i}", 1), (1, f"tr{i}", 2), (2, f"rel{i}", 0)], 0, [0], [f"tl{i}", f"tr{i}"])
        for i in range(n)]
    forks = [Automaton.from_transitions(
        [(0, f"tl{j}", 1), (1, f"rel{j}", 0), (0, f"tr{(j - 1) % n}", 2),
         (2, f"rel{(j - 1) % n}", 0)], 0, [0], [f"tl{j}", f"tr{(j - 1) % n}"])
        for j in range(n)]
    return people, forks


def factory(n: int):
    machines, buffers = machines_family(n)
    hand = [x for k in range(n) for x in ((k, n + k) if k < n - 1 else (k,))]
    return machines, buffers, hand


def dining(n: int):
    people, forks = philosophers(n)
    return people, forks, [x for k in range(n) for x in (n + k, k)]


def timed(plants, specs, order, repeats: int):
    runs, states = [], 0
    for _ in range(repeats):
        started = time.perf_counter()
        states = symbolic_supcon(plants, specs, order=order).n_states
        runs.append(time.perf_counter() - started)
    return states, statistics.median(runs), min(runs), max(runs)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--factory", type=int, default=40)
    parser.add_argument("--philosophers", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", default=str(RESULTS / "order.md"))
    args = parser.parse_args(argv)
    sizes = (20, 15) if args.quick else (args.factory, args.philosophers)
    lines = header(args.repeats, "(min–max)") + [
             "| family | N | states | default order s | hand order s | default / hand |",
             "|---|---:|---:|---:|---:|---:|"]
    for name, build, n in (("factory chain", factory, sizes[0]),
                           ("dining philosophers", dining, sizes[1])):
        plants, specs, hand = build(n)
        states, t_default, lo_d, hi_d = timed(plants, specs, None, args.repeats)
        _, t_hand, lo_h, hi_h = timed(plants, specs, hand, args.repeats)
        lines.append(f"| {name} | {n} | {states:.3g} | {t_default:.2f} ({lo_d:.2f}–{hi_d:.2f}) "
                     f"| {t_hand:.2f} ({lo_h:.2f}–{hi_h:.2f}) | {t_default / t_hand:.2f} |")
        print(lines[-1], flush=True)
    write_table(lines, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
