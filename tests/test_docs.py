"""The code in README.md and docs/*.md runs as written: users copy it.

- ``python`` blocks run, page by page in one namespace, in a scratch directory. A line
  ``print(...)  # → text`` promises its output: the printed line must equal ``text`` (or
  start with it when ``text`` ends with ``…``); a remark after a dash, ``# → 0.0 — proven
  optimal``, is not part of it.
- ``bash`` blocks run line by line with ``bash -e``, page by page in one scratch directory,
  except the commands of :data:`SKIP` (each with its reason). Every ``fibersct`` study
  command of a page, skipped or not, writes to a directory of its own unless it resumes.
"""

from __future__ import annotations

import builtins
import io
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from fibersct.cli import RESULTS_ROOT

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
PROMISE = re.compile(r"#\s*→\s*(.*?)(?:\s+—\s.*)?\s*$")
BASH_TIMEOUT_S = 300

SKIP = {
    "pip install": "installs the package (CI does that itself)",
    "python -m pytest": "this test suite",
    "python -m ruff check": "CI runs the lint and type checks itself",
    "python3 -m venv": "creates an environment and installs the package",
    "dask scheduler": "a server that runs until stopped",
    "dask worker": "a server that runs until stopped",
    "--paper": "the paper's protocol: hours",
    "--scheduler tcp://SCHEDULER": "needs a Dask cluster",
    "python benchmarks/": "benchmarks take minutes to hours",
    "--out runs/hybrid": "about three minutes on 2 cores",
    "--field clustered --targets-per-positioner 2": "half a minute on 2 cores",
    "--populations 7 37 116": "the reproduction's hybrid study: hours",
}


def _blocks(page: Path, language: str) -> list[tuple[int, str]]:
    """``(first line number, code)`` of every block of ``language`` in ``page``."""
    text = page.read_text()
    found = []
    for match in re.finditer(rf"^```{language}\n(.*?)^```", text, flags=re.S | re.M):
        found.append((text[:match.start()].count("\n") + 2, match.group(1)))
    return found


def _scratch(tmp_path: Path) -> Path:
    """A scratch directory for a page's blocks, holding the repository's ``examples/`` (the
    docs read them by that relative path, as a user in a clone does)."""
    (tmp_path / "examples").symlink_to(ROOT / "examples", target_is_directory=True)
    return tmp_path


def _pages(language: str) -> list[Path]:
    return [p for p in PAGES if _blocks(p, language)]


@pytest.mark.parametrize("page", _pages("python"), ids=lambda p: p.name)
def test_python_blocks_run_and_print_what_they_promise(page, tmp_path, monkeypatch):
    monkeypatch.chdir(_scratch(tmp_path))
    printed: dict[tuple[str, int], str] = {}

    def recording_print(*args, **kwargs):
        if kwargs.get("file") is None:
            text = io.StringIO()
            builtins.print(*args, **{**kwargs, "file": text})
            frame = sys._getframe(1)
            printed[(frame.f_code.co_filename, frame.f_lineno)] = text.getvalue().rstrip("\n")
        builtins.print(*args, **kwargs)

    namespace: dict = {"print": recording_print}
    for first, block in _blocks(page, "python"):
        name = f"{page}:{first}"
        code = "\n" * (first - 1) + block  # line numbers of the page in tracebacks
        exec(compile(code, name, "exec"), namespace)
        for number, line in enumerate(block.splitlines(), start=first):
            promise = PROMISE.search(line)
            if promise is None or not line.lstrip().startswith("print("):
                continue
            expected, got = promise.group(1), printed.get((name, number))
            assert got is not None, f"{page.name}:{number}: the line printed nothing"
            if expected.endswith("…"):
                assert got.startswith(expected[:-1].rstrip()), f"{page.name}:{number}: {got!r}"
            else:
                assert got == expected, f"{page.name}:{number}: printed {got!r}"


def _commands(block: str) -> list[str]:
    """The block's commands (continuation lines joined, comments kept)."""
    return [c for c in block.replace("\\\n", " ").splitlines() if c.strip()]


def _skipped(command: str) -> str | None:
    return next((why for key, why in SKIP.items() if key in command), None)


@pytest.mark.parametrize("page", _pages("bash"), ids=lambda p: p.name)
def test_bash_blocks_run(page, tmp_path):
    tmp_path = _scratch(tmp_path)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}"
                                 f"{os.environ.get('PATH', '')}", "MPLBACKEND": "Agg"}
    for first, block in _blocks(page, "bash"):
        for command in _commands(block):
            if command.lstrip().startswith("#") or _skipped(command):
                continue
            run = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", command],
                                 cwd=tmp_path, env=env, capture_output=True, text=True,
                                 timeout=BASH_TIMEOUT_S)
            assert run.returncode == 0, f"{page.name}:{first}: {command}\n{run.stderr[-2000:]}"


def _output_directory(command: str) -> str | None:
    words = shlex.split(command, comments=True)
    if len(words) < 2 or words[0] != "fibersct" or words[1] not in ("states", "hybrid"):
        return None
    if "--resume" in words or "--force" in words:
        return None
    if "--out" in words:
        return words[words.index("--out") + 1]
    return f"{RESULTS_ROOT}/{words[1]}"


@pytest.mark.parametrize("page", _pages("bash"), ids=lambda p: p.name)
def test_study_commands_of_a_page_write_to_their_own_directories(page):
    seen: dict[str, str] = {}
    for _, block in _blocks(page, "bash"):
        for command in _commands(block):
            for part in re.split(r"&&|;", command):
                out = _output_directory(part.strip())
                if out is None:
                    continue
                assert out not in seen, (f"{page.name}: '{part.strip()}' and '{seen[out]}' "
                                         f"both write to {out}")
                seen[out] = part.strip()


def test_every_skipped_command_exists():
    commands = [c for p in _pages("bash") for _, b in _blocks(p, "bash") for c in _commands(b)]
    unused = [key for key in SKIP if not any(key in c for c in commands)]
    assert not unused, f"skip entries that match no command: {unused}"
