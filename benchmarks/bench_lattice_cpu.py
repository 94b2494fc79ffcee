"""The lattice planner's CPU time on bench_sdss's fields: this tree against a git revision,
rounds interleaved.

A machine whose speed drifts (a shared virtual machine: from minute to minute the same code
ran 1.5–2× slower) makes one run of each side meaningless. Here each round runs the fields
once with this tree and once with ``--against`` (checked out into a temporary worktree), in
fresh processes, alternately; the table gives per side the median over the rounds of each
round's median over the seeds, the range of those, and the ratio.

Run: ``python benchmarks/bench_lattice_cpu.py --against REV --rounds 4`` (about 6 minutes;
``--layouts "hex 37" "hex 127"`` for fewer); ``--out FILE`` saves the table.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

MEASURE = """
import json, sys, time
import numpy as np
from benchmarks.bench_sdss import LAYOUTS, collision_free_poses
from models.focal_plane import hex_focal_plane
from models.geometry import PRESETS
from models.lattice import plan_lattice
out = {}
for name in sys.argv[2:]:
    plane = hex_focal_plane(LAYOUTS[name], PRESETS["SDSS_V"])
    for accel in (False, True):
        cpu = []
        for seed in range(int(sys.argv[1])):
            poses = collision_free_poses(plane, np.random.default_rng(seed))
            started = time.process_time()
            plan_lattice(plane, poses, t_max=30.0, seed=seed, acceleration=accel)
            cpu.append(time.process_time() - started)
        out[name + (", accel" if accel else "")] = cpu
print(json.dumps(out))
"""


def measure(tree: Path, layouts: list[str], seeds: int) -> dict:
    """CPU seconds per layout and seed of the lattice planner in ``tree`` (a fresh process
    importing that tree's code)."""
    done = subprocess.run([sys.executable, "-c", MEASURE, str(seeds), *layouts], cwd=tree,
                          env={"PYTHONPATH": str(tree), "PATH": ""}, check=True,
                          capture_output=True, text=True)
    return json.loads(done.stdout)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--against", required=True, help="a git revision to compare with")
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--layouts", nargs="+",
                        default=["hex 37", "hex 127", "hex 547", "500 robots"])
    parser.add_argument("--out", type=Path)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as scratch:
        other = Path(scratch) / "against"
        subprocess.run(["git", "worktree", "add", "--detach", str(other), args.against],
                       cwd=ROOT, check=True, capture_output=True)
        try:
            runs: dict[str, list[dict]] = {"this tree": [], args.against: []}
            started = time.perf_counter()
            for _ in range(args.rounds):
                runs["this tree"].append(measure(ROOT, args.layouts, args.seeds))
                runs[args.against].append(measure(other, args.layouts, args.seeds))
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(other)], cwd=ROOT,
                           check=True, capture_output=True)
    text = _table(runs, args, time.perf_counter() - started)
    print(text)
    if args.out:
        args.out.write_text(text)
    return 0


def _table(runs: dict, args, seconds: float) -> str:
    mine, theirs = runs["this tree"], runs[args.against]
    lines = [f"{date.today()}; {args.rounds} rounds interleaved, {args.seeds} seeds, SDSS_V, "
             f"{seconds:.0f} s", "",
             f"| layout | planner | CPU s this tree: median of round medians (range) | "
             f"CPU s {args.against} | ratio |", "|---|---|---:|---:|---:|"]
    for key in mine[0]:
        a = [statistics.median(r[key]) for r in mine]
        b = [statistics.median(r[key]) for r in theirs]
        layout, _, planner = key.partition(", ")
        lines.append(f"| {layout} | lattice{', ' + planner if planner else ''} | "
                     f"{_spread(a)} | {_spread(b)} | "
                     f"{statistics.median(a) / statistics.median(b):.2f} |")
    return "\n".join(lines) + "\n"


def _spread(values: list[float]) -> str:
    return f"{statistics.median(values):.3f} ({min(values):.3f}–{max(values):.3f})"


if __name__ == "__main__":
    raise SystemExit(main())
