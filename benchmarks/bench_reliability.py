"""The reliability table of docs/reliability.md, measured.

1. Every bad input of ``benchmarks/bad_inputs.py`` and the error it gets.
2. The limit behaviour of each engine at 10^8 states and beyond: exit status, message,
   seconds and peak memory of the command.
3. Interruption: SIGINT and SIGTERM to a study with two workers (``--runs`` times each, plus
   the in-process and Dask backends), SIGKILL: seconds until the command returned, and the
   processes of its session left behind.
4. The results-directory lock: a second run on a directory in use.
5. Determinism: the records of ``--jobs 1``, ``--jobs 2`` and a Dask cluster, compared.

Run: ``python benchmarks/bench_reliability.py --markdown docs/reliability.md`` (about 5
minutes here; ``--runs 3`` for a quick look).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.bad_inputs import CASES, run_case  # noqa: E402
from benchmarks.sessions import stop_study  # noqa: E402
from fibersct.scenarios import TIMING_FIELDS  # noqa: E402
from supervisor.budget import format_size, memory_budget, set_memory_budget  # noqa: E402

STUDY = ["states", "--populations", "2", "3", "4", "5", "--scenarios", "40"]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


_SCRATCH = [""]   # the scratch directory, written DIR in the tables (no machine paths)


def _short(text: str, width: int = 110) -> str:
    if _SCRATCH[0]:
        text = text.replace(_SCRATCH[0], "DIR")
    text = " ".join(text.split()).replace("|", "\\|")
    return text if len(text) <= width else text[:width - 1] + "…"


def bad_inputs(scratch: Path) -> list[str]:
    lines = ["| group | input | status | message | as expected |", "|---|---|---|---|---|"]
    passed = tracebacks = 0
    for k, case in enumerate(CASES):
        folder = scratch / f"case{k}"
        folder.mkdir()
        outcome = run_case(case, folder)
        set_memory_budget(None)
        ok = case.check(outcome)
        passed += ok
        tracebacks += outcome.traceback
        lines.append(f"| {case.group} | {_short(case.name, 60)} | {outcome.status} | "
                     f"`{_short(outcome.message)}` | {'yes' if ok else '**no**'} |")
    summary = (f"{passed} of {len(CASES)} bad inputs get the expected error "
               f"(exit status 2 on the command line, the named exception in the API); "
               f"{tracebacks} tracebacks.")
    print(summary)
    return [summary, "", *lines]


def _gen_files(folder: Path) -> None:
    """30 independent machines, and a transfer line of 30 machines and 29 buffers."""
    from supervisor import Automaton, write_gen

    for i in range(30):
        write_gen(Automaton.from_transitions([("I", f"s{i}", "W"), ("W", f"f{i}", "I")],
                                             "I", ["I"], [f"s{i}"]), folder / f"m{i}.gen")
    write_gen(Automaton.from_transitions([("I", "s0", "W"), ("W", "f0", "I")], "I", ["I"],
                                         ["s0"]), folder / "free.gen")
    for i in range(29):  # buffer i between machine i and i + 1: f_i fills, s_{i+1} empties
        write_gen(Automaton.from_transitions([("0", f"f{i}", "1"), ("1", f"s{i + 1}", "0")],
                                             "0", ["0"], [f"s{i + 1}"]), folder / f"b{i}.gen")


def _measure(argv: list[str], cwd: Path, timeout_s: float) -> dict:
    """Run ``fibersct *argv``: exit status, seconds, the last line it printed, its own peak
    resident memory (``wait4``), whether it printed a traceback."""
    import threading

    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        started = time.monotonic()
        process = subprocess.Popen([sys.executable, "-m", "fibersct", *argv], cwd=cwd,
                                   env=ENV, stdout=out, stderr=err, text=True)
        timer = threading.Timer(timeout_s, process.kill)
        timer.start()
        _, status, usage = os.wait4(process.pid, 0)
        timer.cancel()
        process.returncode = os.waitstatus_to_exitcode(status)
        seconds = time.monotonic() - started
        out.seek(0)
        err.seek(0)
        printed, errors = out.read(), err.read()
    last = (errors.strip() or printed.strip() or " ").splitlines()[-1]
    return dict(status=process.returncode, seconds=seconds, message=last,
                peak=format_size(usage.ru_maxrss * 1024), traceback="Traceback" in errors)


def limits(scratch: Path) -> list[str]:
    folder = scratch / "limits"
    folder.mkdir()
    _gen_files(folder)
    machines = [f"m{i}.gen" for i in range(30)]
    line = [x for i in range(30) for x in (["--plant", f"m{i}.gen"] if i else [])]
    buffers = [x for i in range(1, 29) for x in ("--spec", f"b{i}.gen")]
    runs = [
        ("explicit: 30 independent machines (10^9 states), no --max-states",
         ["synth", machines[0], "free.gen", *[x for m in machines[1:] for x in ("--plant", m)]]),
        ("explicit: a transfer line of 30 machines and 29 buffers, --max-states 10^8",
         ["synth", "m0.gen", "b0.gen", *line, *buffers, "--max-states", "100000000"]),
        ("explicit, --max-memory 1G: the same line",
         ["synth", "m0.gen", "b0.gen", *line, *buffers, "--max-memory", "1G"]),
        ("symbolic: the same line, no limit",
         ["synth", "m0.gen", "b0.gen", *line, *buffers, "--engine", "symbolic"]),
        ("symbolic: the same line, --max-memory 16M",
         ["synth", "m0.gen", "b0.gen", *line, *buffers, "--engine", "symbolic",
          "--max-memory", "16M"]),
        ("symbolic: the same line, --max-nodes 1000",
         ["synth", "m0.gen", "b0.gen", *line, *buffers, "--engine", "symbolic",
          "--max-nodes", "1000"]),
        ("study, grid model, explicit engine, --max-states 10^8, 19 positioners, "
         "2 repaired fields",
         ["states", "--model", "grid", "--engine", "explicit", "--max-states", "100000000",
          "--populations", "19", "--scenarios", "2", "--assigners", "oas",
          "--final-collisions", "resolve", "--jobs", "1", "--format", "json", "--out", "grid"]),
    ]
    lines = [f"Memory budget here: {format_size(memory_budget())} (half the available "
             "memory).", "",
             "| run | exit status | seconds | peak memory | message |", "|---|---|---|---|---|"]
    for name, argv in runs:
        row = _measure(argv, folder, timeout_s=900)
        if argv[0] == "states" and row["status"] == 0:
            records = [json.loads(line) for line in
                       (folder / "grid" / "results.jsonl").read_text().splitlines()]
            row["message"] = "; ".join(f"scenario {r['scenario']}: {r['status']}"
                                       + (f" ({r['reason']})" if r["reason"] else "")
                                       for r in sorted(records, key=lambda r: r["scenario"]))
        print(name, row)
        lines.append(f"| {name} | {row['status']} | {row['seconds']:.1f} | {row['peak']} | "
                     f"`{_short(row['message'], 220)}` |")
    return lines


def interrupts(scratch: Path, runs: int) -> list[str]:
    lines = ["| backend | signal | runs | exit status as expected | seconds to exit: median "
             "| max | processes left | tracebacks | records kept |",
             "|---|---|---|---|---|---|---|---|---|"]
    plans = [("--jobs 2", ["--jobs", "2"], signal.SIGINT, runs),
             ("--jobs 2", ["--jobs", "2"], signal.SIGTERM, runs),
             ("--jobs 1", ["--jobs", "1"], signal.SIGINT, runs),
             ("--jobs 2", ["--jobs", "2"], signal.SIGKILL, max(3, runs // 3))]
    address, cluster = _dask_cluster()
    if address:
        plans.append(("Dask", ["--scheduler", address], signal.SIGINT, max(3, runs // 3)))
    for k, (backend, options, signum, count) in enumerate(plans):
        stops = [stop_study([*STUDY, *options], scratch / f"stop{k}_{r}", signum,
                            after_records=2) for r in range(count)]
        latencies = [s.latency_s if signum != signal.SIGKILL else s.settled_s for s in stops]
        kept = all(s.records_after >= s.records_before for s in stops)
        status = -signum if signum == signal.SIGKILL else 128 + signum
        expected = sum(s.returncode == status for s in stops)
        name = signal.Signals(signum).name + (" (workers gone)" if signum == signal.SIGKILL
                                              else "")
        row = (f"| {backend} | {name} | {count} | {expected} ({status}) | "
               f"{statistics.median(latencies):.2f} | "
               f"{max(latencies):.2f} | {sum(s.orphans for s in stops)} | "
               f"{sum('Traceback' in s.stderr for s in stops)} | {'all' if kept else 'no'} |")
        print(row)
        lines.append(row)
    if cluster is not None:
        cluster.close()
    return lines


def _dask_cluster():
    try:
        from distributed import LocalCluster
    except ImportError:
        return None, None
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    return cluster.scheduler_address, cluster


def lock(scratch: Path) -> list[str]:
    out = scratch / "locked"
    first = subprocess.Popen([sys.executable, "-m", "fibersct", *STUDY[:4], "--scenarios", "10",
                              "--jobs", "2", "--out", str(out), "--format", "json"],
                             env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True)
    results = out / "results.jsonl"
    while not (results.exists() and results.read_text().strip()):
        time.sleep(0.05)
    second = subprocess.run([sys.executable, "-m", "fibersct", *STUDY[:4], "--scenarios", "10",
                             "--jobs", "2", "--out", str(out), "--resume"], env=ENV,
                            capture_output=True, text=True)
    first.wait()
    records = [json.loads(line) for line in results.read_text().splitlines()]
    keys = {(r["population"], r["scenario"], r["assigner"]) for r in records}
    message = second.stderr.strip().splitlines()[-1].replace(str(out), "DIR")
    mentions = str(first.pid) in message
    print("lock:", second.returncode, message)
    return [f"A run on `--out DIR` is in progress (process {first.pid}); a second "
            f"`--resume` on DIR exits with status {second.returncode}: "
            f"`{_short(message, 220)}` "
            f"(names the holder: {'yes' if mentions else 'no'}). The first run ends with "
            f"{len(records)} lines in results.jsonl for {len(keys)} distinct tasks "
            f"(exit status {first.returncode})."]


def _records(path: Path) -> list:
    rows = [json.loads(line) for line in (path / "results.jsonl").read_text().splitlines()]
    return sorted(({k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in rows),
                  key=lambda r: (r["population"], r["scenario"], r["assigner"]))


def determinism(scratch: Path) -> list[str]:
    studies = {"states": ["states", "--populations", "2", "3", "4", "5", "--scenarios", "4"],
               "hybrid": ["hybrid", "--populations", "7", "19", "--scenarios", "2",
                          "--t-max", "10"]}
    address, cluster = _dask_cluster()
    backends = {"--jobs 1": ["--jobs", "1"], "--jobs 2": ["--jobs", "2"]}
    if address:
        backends["Dask (2 workers)"] = ["--scheduler", address]
    lines = ["| study | tasks | " + " | ".join(backends) + " |",
             "|---|---|" + "---|" * len(backends)]
    for name, argv in studies.items():
        got: dict[str, list] = {}
        for backend, options in backends.items():
            out = scratch / f"det_{name}_{backend.split()[0].strip('-')}{len(got)}"
            subprocess.run([sys.executable, "-m", "fibersct", *argv, *options, "--out",
                            str(out), "--format", "json"], env=ENV, check=True,
                           capture_output=True)
            got[backend] = _records(out)
        reference = got["--jobs 1"]
        cells = ["reference" if b == "--jobs 1" else
                 ("identical" if rows == reference else "**differ**")
                 for b, rows in got.items()]
        lines.append(f"| {name} | {len(reference)} | " + " | ".join(cells) + " |")
        print(lines[-1])
    if cluster is not None:
        cluster.close()
    return lines


HEADER = """# Reliability

What a demanding user meets when things go wrong, measured by
`python benchmarks/bench_reliability.py --markdown docs/reliability.md`, which writes this
page. The rules behind the tables:

- **Bad input** gets one line naming the file and line, the option, the state, the event or
  the input at fault. The command line exits with status 2 and prints no traceback; the API
  raises `ValueError` (or its subclasses `ModelError`, `FormatError`), `StateLimitError` or
  `OSError`. The cases are `benchmarks/bad_inputs.py`; `tests/study/test_bad_inputs.py`
  feeds every one of them.
- **Memory.** Every computation that builds a state space stops with `StateLimitError` at a
  memory budget: half the memory available when it starts (`supervisor.budget`; the
  cgroup's limit counts), changed with `--max-memory` or `supervisor.set_memory_budget`.
  The explicit engine estimates its memory from its counts (600 bytes a state, 32 a
  transition: the peaks measured on compositions of 10^5–10^7 states; on dense products
  the estimate is about twice the real peak, so it stops early rather than late); the
  symbolic engine gives the budget to CUDD as its hard limit and stops when CUDD refuses a
  node. `--max-states` and `--max-nodes` are further limits: the first one met stops the
  run. In a study a scenario past a limit is recorded as `over_limit`; elsewhere the
  command line prints one line and exits with status 2. A `MemoryError` that still escapes
  is caught by the command line and reported the same way.
- **Signals.** SIGINT (Ctrl-C) and SIGTERM stop a study: pending tasks are cancelled, the
  workers terminated (killed after 1 s), finished records kept, and the command exits with
  128 + the signal's number. Workers ignore SIGINT and leave by themselves within 0.5 s when
  the study's process is killed outright. With workers the signal is recorded and acted on
  by the loop that collects results: raising it where it lands (inside the executor's locks)
  hung the exit in 1 of about 100 measured runs.
  In the study's own process (`--jobs 1`) the signal raises where it lands, as Ctrl-C does
  in Python; a library can turn it into an error of its own (numpy raised a `TypeError`
  from a comparison of structured arrays, and the run exited with status 1, in 1 of 40
  runs), so an error that follows a signal is reported as the stop (0 of 40 after the fix).
- **One writer per results directory**: `DIR/.lock`, held with `flock` for the life of the
  run and released by the system however the run ends.
"""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10, help="interruptions per signal")
    parser.add_argument("--markdown", type=Path, help="write the tables to this file")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        scratch = Path(folder)
        _SCRATCH[0] = str(scratch)
        sections = {"Bad inputs": bad_inputs(scratch),
                    "Limits": limits(scratch),
                    "Interruption": interrupts(scratch, args.runs),
                    "One writer per results directory": lock(scratch),
                    "Determinism across backends": determinism(scratch)}
    text = [HEADER, f"Measured {date.today()} on {platform.machine()}, {os.cpu_count()} cores, "
            f"Python {platform.python_version()}, by `python benchmarks/bench_reliability.py "
            f"--runs {args.runs}`.", ""]
    for title, lines in sections.items():
        text += [f"### {title}", "", *lines, ""]
    if args.markdown:
        args.markdown.write_text("\n".join(text))
    return 0


if __name__ == "__main__":
    sys.exit(main())
