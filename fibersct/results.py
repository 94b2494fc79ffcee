"""The results directory of a study: its configuration and one JSON line per finished task.

``DIR/config.json`` holds the study's configuration; ``DIR/results.jsonl`` gets one record
per finished task, appended, flushed and synced as soon as the task ends, so an interrupted
run (Ctrl-C, a killed worker, a full disk) loses at most the tasks in flight. A line cut short
by the interruption is dropped when the directory is opened again; ``resume`` continues a run
of the same configuration and refuses any other.

One run writes to a directory at a time: opening it takes an exclusive lock on ``DIR/.lock``
(``flock``, released by the system when the process ends, however it ends), and a second
opening while the first holds it is refused, naming the holder's process.
"""

from __future__ import annotations

import fcntl
import json
import os
from pathlib import Path
from typing import IO

__all__ = ["LOCK_FILE", "ResultsDirectory", "StudyError"]

LOCK_FILE = ".lock"


class StudyError(Exception):
    """A study cannot start or continue (bad configuration, directory, resume)."""


class ResultsDirectory:
    """Open ``path`` for a study with configuration ``config`` (a JSON-ready dict).

    Parameters
    ----------
    path : str or Path
        Created if missing.
    config : dict
    resume : bool
        Continue the run recorded there (its configuration must equal ``config``); with
        nothing there, start it.
    force : bool
        Discard whatever results are there and start over.

    Without ``resume`` or ``force`` a directory that already holds results is refused, so
    that no run is overwritten by accident.

    Examples
    --------
    >>> import tempfile
    >>> folder = tempfile.mkdtemp()
    >>> store = ResultsDirectory(folder, {"command": "states", "seed": 0})
    >>> store.append({"population": 2, "scenario": 0, "assigner": "oas", "states": 9})
    >>> store.close()  # or let the process end: a second run is refused while one is open
    >>> ResultsDirectory(folder, {"command": "states", "seed": 0}, resume=True).done
    {(2, 0, 'oas')}
    """

    def __init__(self, path, config: dict, *, resume: bool = False, force: bool = False):
        self.path = Path(path)
        self.config = config
        self.config_file = self.path / "config.json"
        self.results_file = self.path / "results.jsonl"
        self.records: dict[tuple, dict] = {}
        if self.path.exists() and not self.path.is_dir():
            raise StudyError(f"{self.path} exists and is not a directory")
        self.path.mkdir(parents=True, exist_ok=True)
        self._lock: IO[str] | None = _lock(self.path / LOCK_FILE)
        try:
            self._open(resume, force)
        except BaseException:
            self.close()
            raise

    def _open(self, resume: bool, force: bool) -> None:
        config = self.config
        has_results = self.results_file.exists() and self.results_file.stat().st_size > 0
        if resume and (self.config_file.exists() or has_results):
            if not self.config_file.exists():
                raise StudyError(f"{self.config_file}: missing, so the results beside it "
                                 "cannot be resumed; --force starts over")
            theirs = self._read_config()
            if theirs != config:
                differ = sorted(k for k in set(theirs) | set(config)
                                if theirs.get(k) != config.get(k))
                raise StudyError(f"{self.config_file}: the run there has another "
                                 f"configuration ({', '.join(differ)} differ); resume it with "
                                 f"its own options or choose another --out")
            self._load()
        elif has_results and not force:
            raise StudyError(f"{self.results_file} already holds results; pass --resume to "
                             "continue that run, --force to start over, or choose another "
                             "--out")
        else:
            self.results_file.write_text("")
        self.config_file.write_text(json.dumps(config, indent=2) + "\n")

    def __enter__(self) -> ResultsDirectory:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release the directory's lock (the end of the process releases it too)."""
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    @property
    def done(self) -> set[tuple]:
        """Keys ``(population, scenario, assigner)`` of the tasks already recorded."""
        return set(self.records)

    def append(self, record: dict) -> None:
        """Write one finished task's record to disk now (flushed and synced)."""
        line = json.dumps(record, allow_nan=False) + "\n"
        with open(self.results_file, "a", encoding="utf-8") as out:
            out.write(line)
            out.flush()
            os.fsync(out.fileno())
        self.records[_key(record)] = record

    def _read_config(self) -> dict:
        try:
            return json.loads(self.config_file.read_text())
        except json.JSONDecodeError as error:
            raise StudyError(f"{self.config_file}:{error.lineno}: not a configuration "
                             f"({error.msg})") from None

    def _load(self) -> None:
        if not self.results_file.exists():
            return
        data = self.results_file.read_bytes()
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as error:
            bad_line = data[:error.start].count(b"\n") + 1
            raise StudyError(f"{self.results_file}:{bad_line}: not UTF-8 text (byte "
                             f"0x{data[error.start]:02x}); the file is damaged: fix or "
                             "remove that line, or --force to start over") from None
        lines = text.split("\n")
        kept = 0
        for number, line in enumerate(lines, start=1):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
                key = _key(record)
            except (json.JSONDecodeError, KeyError, TypeError) as error:
                if number >= len(lines) - 1:   # the last line, cut short by an interruption
                    break
                raise StudyError(f"{self.results_file}:{number}: not a result record "
                                 f"({error})") from None
            self.records[key] = record
            kept += len(line) + 1
        if kept != len(text):  # drop the cut line so that appends start on a fresh line
            self.results_file.write_text("".join(json.dumps(r) + "\n"
                                                 for r in self.records.values()))


def _lock(path: Path) -> IO[str]:
    """An open handle holding an exclusive lock on ``path``; StudyError if another process
    holds it."""
    handle = open(path, "a+", encoding="utf-8")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.seek(0)
        holder = handle.read().strip() or "unknown"
        handle.close()
        raise StudyError(f"{path.parent} is in use by another run (process {holder}); wait "
                         "for it to finish or choose another --out") from None
    handle.seek(0)
    handle.truncate()
    handle.write(f"{os.getpid()}\n")
    handle.flush()
    return handle


def _key(record: dict) -> tuple:
    return (int(record["population"]), int(record["scenario"]), str(record["assigner"]))
