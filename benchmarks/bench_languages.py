"""The regular operations of the DES core against libFAUDES, in one process, same models.

Operands: the supervisor S of the machines family of ``bench_core`` (a chain of N Wonham
machines with one-slot buffers) and the plant P of the same chain (their synchronous
product). Operations: ``complement(S)``, ``prefix_closure(S)``, ``union(S, P)``,
``concatenation(S, S)``, ``kleene_star(S)`` against libFAUDES's ``LanguageComplement``,
``PrefixClosure``, ``LanguageUnion``, ``LanguageConcatenate`` and ``KleeneClosure``. A row:
result size, median seconds of ``--repeats`` runs for each, the ratio, and the peak resident
memory each run added (``benchmarks.peer.peak_added``). The two results are checked for
language equality at the smallest size (``LanguageEquality``), so a fast wrong answer cannot
pass.

Run: ``python benchmarks/bench_languages.py`` (N = 7, 8, 9: about five minutes) or
``--quick`` (N = 6, 7). Writes ``benchmarks/results/languages.md``.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.bench_core import machines_family, measure  # noqa: E402
from benchmarks.peer import faudes, to_faudes  # noqa: E402
from benchmarks.tables import family_parser, header, write_table  # noqa: E402
from supervisor import (  # noqa: E402
    complement,
    concatenation,
    kleene_star,
    prefix_closure,
    supcon,
    sync,
    union,
)


def _in_place(operation):
    def run(system):
        copy = faudes.System(system)
        operation(copy)
        return copy
    return run


def _into(operation):
    def run(*systems):
        out = faudes.System()
        operation(*systems, out)
        return out
    return run


def cases(s, p):
    """(name, ours, peer, peer operands) per operation."""
    return [("complement", lambda: complement(s), _in_place(faudes.LanguageComplement), "s"),
            ("prefix_closure", lambda: prefix_closure(s), _in_place(faudes.PrefixClosure), "s"),
            ("union", lambda: union(s, p), _into(faudes.LanguageUnion), "sp"),
            ("concatenation", lambda: concatenation(s, s), _into(faudes.LanguageConcatenate),
             "ss"),
            ("kleene_star", lambda: kleene_star(s), _in_place(faudes.KleeneClosure), "s")]


def main(argv=None) -> int:
    args = family_parser(__doc__, [7, 8, 9], "languages.md", budget=20.0).parse_args(argv)
    sizes = [6, 7] if args.quick else args.sizes
    lines = header(args.repeats) + [
             "| N | operation | operand states | result states | fibersct s | libFAUDES s | "
             "ratio | fibersct MiB | libFAUDES MiB |",
             "|---:|---|---:|---:|---:|---:|---:|---:|---:|"]
    for k, n in enumerate(sizes):
        plants, specs = machines_family(n)
        s, p = supcon(plants, specs), sync(plants)
        peer = {"s": to_faudes(s), "p": to_faudes(p)}
        for name, ours, theirs, operands in cases(s, p):
            t_ours, m_ours, mine, _ = measure(ours, args.repeats, args.budget)
            systems = [peer[c] for c in operands]
            t_peer, m_peer, result, _ = measure(lambda: theirs(*systems), args.repeats,
                                                args.budget)
            if k == 0 and not faudes.LanguageEquality(to_faudes(mine), result):
                raise SystemExit(f"MISMATCH {name} at N = {n}")
            lines.append(f"| {n} | {name} | {s.n_states:,} | {mine.n_states:,} | "
                         f"{t_ours:.3f} | {t_peer:.3f} | {t_peer / t_ours:.1f}× | "
                         f"{m_ours:.0f} | {m_peer:.0f} |")
            print(lines[-1], flush=True)
    write_table(lines, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
