"""Reading and writing libFAUDES ``.gen`` files, against libFAUDES, on one big automaton.

The automaton is the synchronous product of ``--machines`` Wonham machines (3 states, 4
events each; 3^N states). It is written once by ``write_gen`` (timed), then read back by
``read_gen`` and by libFAUDES (``faudes.Generator.Read``), each run in the same process with
the peak resident memory it added (``benchmarks.peer.peak_added``); the median of
``--repeats`` runs. The read automaton is checked to have the sizes written.

Run: ``python benchmarks/bench_genfile.py`` (3^13 = 1.6·10^6 states, about 2 minutes here)
or ``--machines 10`` for a quick look; ``--markdown FILE`` saves the table.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import tempfile
from datetime import date
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.bench_core import wonham_machine  # noqa: E402
from benchmarks.peer import faudes, peak_added  # noqa: E402
from supervisor import read_gen, sync, write_gen  # noqa: E402


def _median(runs):
    return statistics.median(r[1] for r in runs), max(r[2] for r in runs)


def _automaton_bytes(a) -> int:
    """The memory an automaton holds: its arrays and its state labels."""
    arrays = sum(x.nbytes for x in (a.src, a.event, a.dst, a.offsets, a.marked))
    labels = a.state_labels or ()
    return arrays + sys.getsizeof(labels) + sum(sys.getsizeof(x) for x in labels)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--machines", type=int, default=13)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--markdown", type=Path)
    args = parser.parse_args(argv)
    a = sync([wonham_machine(k) for k in range(args.machines)])
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "big.gen"
        writes = [peak_added(lambda: write_gen(a, path)) for _ in range(args.repeats)]
        size = path.stat().st_size
        reads = [peak_added(lambda: read_gen(path)) for _ in range(args.repeats)]
        back = reads[0][0]
        assert (back.n_states, back.n_transitions) == (a.n_states, a.n_transitions)
        peer = []
        if faudes is not None:
            def peer_read():
                g = faudes.Generator()
                g.Read(str(path))
                return g.Size(), g.TransRelSize()
            peer = [peak_added(peer_read) for _ in range(args.repeats)]
            assert peer[0][0] == (a.n_states, a.n_transitions)
    own_mib = _automaton_bytes(back) / 2**20
    write_s, write_mib = _median(writes)
    read_s, read_mib = _median(reads)
    lines = [f"Measured {date.today()} ({platform.machine()}, Python "
             f"{platform.python_version()}): {a.n_states:,} states, {a.n_transitions:,} "
             f"transitions, a {size / 2**20:.0f} MiB file; median of {args.repeats} runs, "
             f"peak memory added. The automaton read holds {own_mib:.0f} MiB (its arrays "
             f"and state labels); reading takes {read_s / write_s:.2f}× the time of "
             f"writing.", "",
             "| operation | seconds | peak MiB | libFAUDES seconds | libFAUDES peak MiB | "
             "libFAUDES / fibersct |", "|---|---|---|---|---|---|",
             f"| write_gen | {write_s:.2f} | {write_mib:.0f} | | | |"]
    if peer:
        peer_s, peer_mib = _median(peer)
        lines.append(f"| read_gen | {read_s:.2f} | {read_mib:.0f} | {peer_s:.2f} | "
                     f"{peer_mib:.0f} | {peer_s / read_s:.1f}× |")
    else:
        lines.append(f"| read_gen | {read_s:.2f} | {read_mib:.0f} | — | — | — |")
    print("\n".join(lines))
    if args.markdown:
        args.markdown.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
