"""What the family benchmarks share: their command line and their saved table.

``family_parser`` gives ``--sizes``, ``--repeats``, ``--budget``, ``--quick`` and ``--out``;
``header`` the machine line and ``write_table`` saves the lines as ``benchmarks/results/<name>``
and prints them.
"""

from __future__ import annotations

import argparse
import platform
from datetime import date
from pathlib import Path

RESULTS = Path(__file__).parent / "results"


def family_parser(doc: str, sizes: list[int], out_name: str,
                  budget: float = 60.0) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=sizes)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--budget", type=float, default=budget,
                        help="a run longer than this is not repeated")
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", default=str(RESULTS / out_name))
    return parser


def header(repeats: int, note: str = "") -> list[str]:
    """The machine line of a table and a blank line."""
    extra = f"; {note}" if note else ""
    return [f"Machine: {platform.machine()}, Python {platform.python_version()}; "
            f"{date.today()}; median of {repeats}{extra}", ""]


def write_table(lines: list[str], out: str | Path) -> None:
    text = "\n".join(lines) + "\n"
    Path(out).write_text(text)
    print(text)
