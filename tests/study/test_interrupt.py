"""A signal stops a study at once, keeps what finished and leaves no process behind."""

import json
import os
import signal
import sys

import pytest

from benchmarks.sessions import stop_study
from fibersct.runner import Interrupted, run_tasks, stopping_on_signals
from fibersct.scenarios import Task

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="counts processes in /proc")

STUDY = ["states", "--populations", "2", "3", "4", "5", "--scenarios", "40"]
STOP_WITHIN_S = 5.0


@pytest.mark.parametrize("jobs, signum", [(2, signal.SIGINT), (2, signal.SIGTERM),
                                          (1, signal.SIGINT)])
def test_a_signal_stops_the_run_and_its_workers(tmp_path, jobs, signum):
    stopped = stop_study([*STUDY, "--jobs", str(jobs)], tmp_path / "out", signum,
                         after_records=2)
    assert stopped.returncode == 128 + signum
    assert stopped.latency_s < STOP_WITHIN_S
    assert stopped.orphans == 0
    assert "Traceback" not in stopped.stderr
    assert "rerun with --resume" in stopped.stderr
    lines = (tmp_path / "out" / "results.jsonl").read_text().splitlines()
    assert len(lines) == stopped.records_after >= stopped.records_before >= 2
    assert all(json.loads(line)["population"] in (2, 3, 4, 5) for line in lines)


def test_workers_of_a_killed_run_exit_by_themselves(tmp_path):
    stopped = stop_study([*STUDY, "--jobs", "2"], tmp_path / "out", signal.SIGKILL)
    assert stopped.returncode == -signal.SIGKILL
    assert stopped.orphans == 0


class _SignalledStudy:
    """A study whose task receives ``signum`` inside a library that turns the interrupt
    into an error of its own (as numpy does inside a structured-array comparison)."""

    def __init__(self, signum: int | None):
        self.signum = signum

    def run(self, task):
        try:
            if self.signum is not None:
                os.kill(os.getpid(), self.signum)
            raise TypeError("a task's own error")
        except KeyboardInterrupt:
            raise TypeError("a library's error in place of the interrupt") from None


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_error_that_follows_a_signal_in_process_is_the_stop(signum):
    with pytest.raises(Interrupted) as stopped:
        with stopping_on_signals(raise_now=True) as stop:
            run_tasks(_SignalledStudy(signum), [Task(2, 0, "oas")], list,
                      jobs=1, stop=stop)
    assert stopped.value.signum == signum
    assert isinstance(stopped.value.__cause__, TypeError)


def test_an_error_without_a_signal_stays_the_error():
    with pytest.raises(TypeError, match="task's own"):
        with stopping_on_signals(raise_now=True) as stop:
            run_tasks(_SignalledStudy(None), [Task(2, 0, "oas")], list,
                      jobs=1, stop=stop)
