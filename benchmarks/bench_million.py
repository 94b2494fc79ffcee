"""Every operation of the DES core on a 10^6-state input, fibersct alone.

Inputs, from the machines family of ``bench_core`` (a chain of N Wonham machines with
one-slot buffers; ``--machines``, default 10):

- ``S``: the supervisor ``supcon(machines, buffers)`` (786,432 states at N = 10);
- ``P``: the plant, the product of the machines (59,049 states at N = 10), with every
  breakdown ``break<k>`` unobservable where an operation reads observability;
- for ``sync``, the product of N + 3 machines (1,594,323 states at N = 10);
- ``S~``: S with every ``finish<k>`` and ``break<k>`` renamed ``end<k>``, a
  nondeterministic transition list for ``determinize``.

Each operation runs in a fresh process (so that its peak memory is its own, and a slow one
can be stopped): the median of ``--repeats`` runs, the peak resident memory a run added
(``benchmarks.peer.peak_added``), and the size of the result. An operation over
``--timeout`` seconds is stopped and shown as such: the table says what does not scale, and
docs/performance.md says why. libFAUDES is measured at these sizes by the other
benchmarks (bench_core, bench_languages, bench_observation, bench_genfile), where it
finishes.

Run: ``python benchmarks/bench_million.py`` (about 15 minutes here) or ``--machines 8`` for
a quick look. Writes ``benchmarks/results/million.md``.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import platform
import statistics
import sys
import tempfile
from datetime import date
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.bench_core import machines_family  # noqa: E402
from benchmarks.peer import peak_added  # noqa: E402

OPERATIONS = [
    "sync", "supcon", "accessible", "coaccessible", "trim", "is_nonblocking",
    "is_controllable", "minimize", "project", "complement", "prefix_closure", "union",
    "concatenation", "kleene_star", "determinize", "language_equal", "language_included",
    "isomorphic", "is_nonconflicting", "is_normal", "supnorm", "is_observer",
    "is_observable", "supreduce", "write_gen", "read_gen",
]
HIDDEN = "break"
"""Events whose name starts with this are unobservable."""


def inputs(n: int) -> dict:
    import supervisor as sc

    machines, buffers = machines_family(n)
    plant = sc.sync(machines)
    seen = np.array([not e.startswith(HIDDEN) for e in plant.events], dtype=bool)
    hidden = sc.Automaton(plant.n_states, plant.events, plant.controllable, plant.src,
                          plant.event, plant.dst, plant.marked, plant.init, presorted=True,
                          observable=seen)
    s = sc.supcon(machines, buffers)
    return dict(machines=machines, buffers=buffers, P=plant, Ph=hidden, S=s)


def _renamed_transitions(s):
    """S's transitions with ``finish<k>`` and ``break<k>`` both called ``end<k>``."""
    names = [e.replace("finish", "end").replace("break", "end") for e in s.events]
    return ([(int(a), names[e], int(b)) for a, e, b in zip(s.src, s.event, s.dst)],
            sorted(set(names)), [names[e] for e in np.flatnonzero(s.controllable)])


def operation(name: str, data: dict, folder: str):
    """A zero-argument function running ``name`` on the inputs, and its result's size."""
    import supervisor as sc
    from supervisor.modular import is_nonconflicting
    from supervisor.observation import is_normal

    s, p, ph = data["S"], data["P"], data["Ph"]
    kept = [e for e in s.events if not e.startswith("break")]
    sh = sc.Automaton(s.n_states, s.events, s.controllable, s.src, s.event, s.dst, s.marked,
                      s.init, presorted=True, observable=[e in kept for e in s.events])
    path = Path(folder) / "s.gen"
    if name == "read_gen":
        sc.write_gen(s, path)
    if name == "determinize":
        triples, events, controllable = _renamed_transitions(s)
    perm = np.random.default_rng(0).permutation(s.n_states)
    shuffled = sc.Automaton(s.n_states, s.events, s.controllable, perm[s.src], s.event,
                            perm[s.dst], s.marked[np.argsort(perm)], int(perm[s.init]))
    table = {
        "sync": lambda: sc.sync(machines_family(len(data["machines"]) + 3)[0]),
        "supcon": lambda: sc.supcon(data["machines"], data["buffers"]),
        "accessible": lambda: sc.accessible(s),
        "coaccessible": lambda: sc.coaccessible(s),
        "trim": lambda: sc.trim(s),
        "is_nonblocking": lambda: sc.is_nonblocking(s),
        "is_controllable": lambda: sc.is_controllable(p, s),
        "minimize": lambda: sc.minimize(s),
        "project": lambda: sc.project(s, kept),
        "complement": lambda: sc.complement(s),
        "prefix_closure": lambda: sc.prefix_closure(s),
        "union": lambda: sc.union(s, p),
        "concatenation": lambda: sc.concatenation(s, s),
        "kleene_star": lambda: sc.kleene_star(s),
        "determinize": lambda: sc.determinize(triples, s.init, np.flatnonzero(s.marked),
                                              events=events, controllable=controllable),
        "language_equal": lambda: sc.language_equal(s, shuffled),
        "language_included": lambda: sc.language_included(s, p),
        "isomorphic": lambda: sc.isomorphic(s, shuffled),
        "is_nonconflicting": lambda: is_nonconflicting([s, p]),
        "is_normal": lambda: is_normal(ph, sh),
        "supnorm": lambda: sc.supnorm(ph, sh, closed=True),
        "is_observer": lambda: sc.is_observer(s, kept, "both"),
        "is_observable": lambda: sc.is_observable(ph, sh),
        "supreduce": lambda: sc.supreduce(data["machines"], s),
        "write_gen": lambda: sc.write_gen(s, path),
        "read_gen": lambda: sc.read_gen(path),
    }
    return table[name]


def size(result) -> str:
    if hasattr(result, "n_states"):
        return f"{result.n_states:,} states"
    return "—" if result is None else str(result)


def _child(name: str, n: int, repeats: int, out) -> None:
    data = inputs(n)
    with tempfile.TemporaryDirectory() as folder:
        run = operation(name, data, folder)
        runs = [peak_added(run) for _ in range(repeats)]
    out.send(dict(seconds=[r[1] for r in runs], mib=max(r[2] for r in runs),
                  result=size(runs[0][0]), S=data["S"].n_states, P=data["P"].n_states))


def measure(name: str, n: int, repeats: int, timeout: float) -> dict:
    context = multiprocessing.get_context("forkserver")
    receive, send = context.Pipe(duplex=False)
    child = context.Process(target=_child, args=(name, n, repeats, send))
    child.start()
    send.close()
    if receive.poll(timeout):
        row = receive.recv()
        child.join()
        return dict(operation=name, **row)
    child.kill()
    child.join()
    return dict(operation=name, timeout=timeout)


def format_row(row: dict) -> str:
    if "timeout" in row:
        return f"| {row['operation']} | over {row['timeout']:.0f} s | | | |"
    seconds = row["seconds"]
    spread = f"{min(seconds):.3f}–{max(seconds):.3f}" if len(seconds) > 1 else "1 run"
    return (f"| {row['operation']} | {statistics.median(seconds):.3f} | {spread} | "
            f"{row['mib']:.0f} | {row['result']} |")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--machines", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=300.0)
    parser.add_argument("--only", nargs="+", choices=OPERATIONS, default=OPERATIONS)
    parser.add_argument("--markdown", type=Path,
                        default=Path(__file__).parent / "results" / "million.md")
    args = parser.parse_args(argv)
    rows = []
    for name in args.only:
        row = measure(name, args.machines, args.repeats, args.timeout)
        rows.append(row)
        print(json.dumps(row), flush=True)
    sizes = next((r for r in rows if "S" in r), {})
    lines = [f"Measured {date.today()} ({platform.machine()}, Python "
             f"{platform.python_version()}): the machines family at N = {args.machines}, "
             f"S = {sizes.get('S', 0):,} states, P = {sizes.get('P', 0):,} states; median "
             f"of {args.repeats} runs, each operation in a fresh process, peak memory added.",
             "", "| operation | seconds | range | peak MiB | result |", "|---|---:|---|---:|---|"]
    lines += [format_row(r) for r in rows]
    print("\n".join(lines))
    args.markdown.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
