"""Reduction, localization and modular control in the DES core against libFAUDES, in one
process, same models.

Model: the machines family of ``bench_core``, a chain of N Wonham machines with one-slot
buffers: plant P (the machines), supervisor S = supcon(P, buffers). Operations:

- ``supreduce(P, S)`` — ``SupReduce``: reduced sizes side by side, each checked control
  equivalent (the closed loop with the plant equals P ∥ S, generated and marked);
- ``localize(machines, S)`` with each marking option — no peer (libFAUDES has no
  localization): the largest local controller and the sum of their states, checked control
  equivalent together;
- ``local_modular_supcon(machines, buffers)`` — one supervisor per buffer on its two machines,
  then the nonconflict check; the check alone against ``IsNonblocking`` of the supervisors.

A row: the sizes, median seconds of ``--repeats`` runs for each, the ratio, and the peak
resident memory each run added (``benchmarks.peer.peak_added``).

``SupReduce`` runs only up to ``--peer-reduce-up-to`` states (200): at N = 5 (768 states) it
had not finished after 12 minutes.

Run: ``python benchmarks/bench_research.py`` (N = 3 to 7) or ``--quick`` (N = 3, 4). Writes
``benchmarks/results/research.md``.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.bench_core import machines_family, measure  # noqa: E402
from benchmarks.peer import faudes, from_faudes, lift, to_faudes  # noqa: E402
from benchmarks.tables import family_parser, header, write_table  # noqa: E402
from supervisor import (  # noqa: E402
    is_nonconflicting,
    local_modular_supcon,
    localize,
    supcon,
    supreduce,
    sync,
)
from supervisor.reduction import LOCALIZE_MARKING  # noqa: E402
from tests.supervisor.strategies import control_equivalent  # noqa: E402


def reduction_rows(n: int, plant, sup, machines, args) -> list[str]:
    fp, fs = to_faudes(plant), lift(to_faudes(sup), to_faudes(plant))
    t_ours, m_ours, reduced, _ = measure(lambda: supreduce(plant, sup), args.repeats,
                                         args.budget)
    ours_ok = "yes" if control_equivalent(plant, sup, reduced) else "NO"
    if sup.n_states > args.peer_reduce_up_to:
        rows = [f"| {n} | supreduce | {sup.n_states:,} | {reduced.n_states} / not run | "
                f"{ours_ok} | {t_ours:.3f} | not run | — | {m_ours:.0f} | — |"]
    else:
        t_peer, m_peer, theirs, _ = measure(lambda: faudes.SupReduce(fp, fs), args.repeats,
                                            args.budget)
        peer = from_faudes(theirs)
        peer_ok = "yes" if control_equivalent(plant, sup, peer) else "NO"
        rows = [f"| {n} | supreduce | {sup.n_states:,} | {reduced.n_states} / "
                f"{peer.n_states} | {ours_ok} / {peer_ok} | {t_ours:.3f} | {t_peer:.3f} | "
                f"{t_peer / t_ours:.1f}× | {m_ours:.0f} | {m_peer:.0f} |"]
    for marking in LOCALIZE_MARKING:
        t_loc, m_loc, local, _ = measure(lambda: localize(machines, sup, marking=marking),
                                         args.repeats, args.budget)
        sizes = [c.n_states for c in local]
        ok = "yes" if control_equivalent(plant, sup, *local) else "NO"
        rows.append(f"| {n} | localize (marking: {marking}) | {sup.n_states:,} | largest "
                    f"{max(sizes)}, sum {sum(sizes)} | {ok} | {t_loc:.3f} | — | — | "
                    f"{m_loc:.0f} | — |")
    return rows


def modular_rows(n: int, machines, buffers, args) -> list[str]:
    t_mod, m_mod, result, _ = measure(lambda: local_modular_supcon(machines, buffers),
                                      args.repeats, args.budget)
    sups = result.supervisors
    vector = faudes.GeneratorVector()
    for s in sups:
        vector.Append(to_faudes(s))
    t_ours, m_ours, answer, _ = measure(lambda: is_nonconflicting(sups), args.repeats,
                                        args.budget)
    t_peer, m_peer, expected, _ = measure(lambda: bool(faudes.IsNonblocking(vector)),
                                          args.repeats, args.budget)
    if answer != expected or answer != result.nonconflicting:
        raise SystemExit(f"MISMATCH nonconflict at N = {n}")
    size = sum(s.n_states for s in sups)
    return [f"| {n} | local_modular_supcon | {len(sups)} specs | {size} (sum) | "
            f"{answer} | {t_mod:.3f} | — | — | {m_mod:.0f} | — |",
            f"| {n} | is_nonconflicting | {len(sups)} supervisors | {answer} | "
            f"{answer == expected} | {t_ours:.3f} | {t_peer:.3f} | {t_peer / t_ours:.1f}× | "
            f"{m_ours:.0f} | {m_peer:.0f} |"]


def main(argv=None) -> int:
    parser = family_parser(__doc__, [3, 4, 5, 6, 7], "research.md")
    parser.add_argument("--peer-reduce-up-to", type=int, default=200,
                        help="run SupReduce only on supervisors this small (768 states took "
                             "it over 12 minutes)")
    args = parser.parse_args(argv)
    sizes = [3, 4] if args.quick else args.sizes
    lines = header(args.repeats) + [
             "| N | operation | operand | result (ours / libFAUDES) | checked | fibersct s | "
             "libFAUDES s | ratio | fibersct MiB | libFAUDES MiB |",
             "|---:|---|---:|---|---|---:|---:|---:|---:|---:|"]
    for n in sizes:
        machines, buffers = machines_family(n)
        plant = sync(machines)
        sup = supcon(plant, buffers)
        for row in reduction_rows(n, plant, sup, machines, args) + modular_rows(
                n, machines, buffers, args):
            lines.append(row)
            print(row, flush=True)
    write_table(lines, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
