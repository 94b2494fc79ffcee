"""Stop a study run with a signal and count what it leaves behind (Linux ``/proc``).

A run is started in a session of its own, so that every process it creates (the parent, the
forkserver, the resource tracker, the workers) carries the session id whatever its parent
becomes; the processes left in that session after the stop are the orphans. Used by the
tests of interruption and by ``bench_reliability.py``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Stopped", "session_processes", "stop_study"]

SETTLE_S = 5.0
"""How long the processes of a stopped run get to disappear before they count as orphans."""


def session_processes(session: int) -> list[int]:
    """The pids of the live (not zombie) processes in ``session``."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()  # after "pid (comm) "
        state, sid = fields[0], int(fields[3])
        if sid == session and state != "Z":
            found.append(int(entry.name))
    return sorted(found)


@dataclass
class Stopped:
    """What happened to one run stopped by a signal."""

    returncode: int
    latency_s: float        # from the signal to the parent's exit
    settled_s: float        # from the signal until the session held no process
    orphans: int            # processes still in the session SETTLE_S after the signal
    records_before: int     # result lines when the signal was sent
    records_after: int      # result lines after the run ended
    stderr: str


def _lines(path: Path) -> int:
    try:
        return sum(1 for line in path.read_text(errors="replace").splitlines() if line.strip())
    except OSError:
        return 0


def stop_study(argv: list[str], out: Path, signum: int = signal.SIGINT, *,
               after_records: int = 1, timeout_s: float = 120.0) -> Stopped:
    """Run ``fibersct *argv --out out``, send ``signum`` to its parent process once
    ``after_records`` more results are saved, and measure the stop. ``out`` must not hold
    results unless ``argv`` resumes them."""
    results = Path(out) / "results.jsonl"
    after_records += _lines(results)
    errors = tempfile.TemporaryFile(mode="w+")  # not a pipe: orphans would hold it open
    process = subprocess.Popen([sys.executable, "-m", "fibersct", *argv, "--out", str(out)],
                               stdout=subprocess.DEVNULL, stderr=errors, text=True,
                               start_new_session=True)
    deadline = time.monotonic() + timeout_s
    while _lines(results) < after_records and process.poll() is None:
        if time.monotonic() > deadline:
            process.kill()
            raise TimeoutError(f"{' '.join(argv)}: no {after_records} records in {timeout_s} s")
        time.sleep(0.05)
    before = _lines(results)
    sent = time.monotonic()
    os.kill(process.pid, signum)
    process.wait(timeout=timeout_s)
    latency = time.monotonic() - sent
    errors.seek(0)
    stderr = errors.read()
    errors.close()
    while session_processes(process.pid) and time.monotonic() - sent < SETTLE_S:
        time.sleep(0.02)
    settled = time.monotonic() - sent
    left = session_processes(process.pid)
    for pid in left:  # do not leave them to the next measurement
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return Stopped(process.returncode, latency, settled, len(left), before, _lines(results),
                   stderr)
