"""The end of a run: the summary as a terminal table, CSV, JSON lines or Markdown, and files.

``table`` and ``markdown`` show a selection of the columns (median, mean and the 10th–90th
percentile range of the main metrics, status counts); ``csv`` and ``json`` hold every key of
the summary rows (:mod:`fibersct.metrics`).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

__all__ = ["format_summary", "format_table", "write_summary"]

_COLUMNS = {
    "states": [
        ("population", "population", None), ("assigner", "assigner", None),
        ("scenarios", "scenarios", None), ("assigned median", "assigned_median", "number"),
        ("kept median", "coordinated_median", "number"), ("ok", "status_ok", None),
        ("empty", "status_empty", None), ("over limit", "status_over_limit", None),
        ("non-empty, size unknown", "status_nonempty", None),
        ("states median", "states_median", "count"),
        ("states p10–p90", ("states_p10", "states_p90"), "count"),
        ("states mean", "states_mean", "count"),
        ("largest comp. median", "largest_component_median", "count"),
        ("modular median", "modular_states_median", "count"),
        ("reduced median", "reduced_states_median", "count"),
        ("synthesis s median", "synthesis_seconds_median", "seconds"),
    ],
    "hybrid": [
        ("population", "population", None), ("assigner", "assigner", None),
        ("scenarios", "scenarios", None),
        ("assigned median", "assigned_median", "number"),
        ("kept median", "coordinated_median", "number"),
        ("converged median", "converged_median", "number"),
        ("of assigned median", "convergence_of_assigned_median", "percent"),
        ("convergence median", "convergence_rate_median", "percent"),
        ("convergence mean", "convergence_rate_mean", "percent"),
        ("convergence p10–p90", ("convergence_rate_p10", "convergence_rate_p90"), "percent"),
        ("deadlocks median", "deadlocks_median", "number"),
        ("deadlocks mean", "deadlocks_mean", "number"),
        ("collisions mean", "collisions_mean", "number"),
    ],
}


def _cell(value, kind) -> str:
    if value is None:
        return "—"
    if kind == "count":
        return f"{value:,.0f}" if value < 1e6 else f"{value:.3g}"
    if kind == "seconds":
        return f"{value:.3f}"
    if kind == "percent":
        return f"{100 * value:.1f} %"
    if kind == "number":
        return f"{value:.1f}"
    return str(value)


def _table_cells(command: str, rows: list[dict]) -> tuple[list[str], list[list[str]]]:
    columns = _COLUMNS[command]
    body = []
    for row in rows:
        cells = []
        for _, key, kind in columns:
            if isinstance(key, tuple):
                low, high = (row[k] for k in key)
                cells.append("—" if low is None else f"{_cell(low, kind)}–{_cell(high, kind)}")
            else:
                cells.append(_cell(row[key], kind))
        body.append(cells)
    return [title for title, _, _ in columns], body


def format_summary(command: str, rows: list[dict], fmt: str) -> str:
    """The summary rows in ``fmt``: ``table``, ``markdown``, ``csv`` or ``json``."""
    if fmt == "json":
        return "".join(json.dumps(row) + "\n" for row in rows)
    if fmt == "csv":
        out = io.StringIO()
        if rows:
            writer = csv.DictWriter(out, fieldnames=list(rows[0]), lineterminator="\n")
            writer.writeheader()
            writer.writerows({k: "" if v is None else v for k, v in row.items()}
                             for row in rows)
        return out.getvalue()
    titles, body = _table_cells(command, rows)
    if fmt == "markdown":
        lines = ["| " + " | ".join(titles) + " |",
                 "|" + "|".join("---" if x < 2 else "---:" for x in range(len(titles))) + "|"]
        lines += ["| " + " | ".join(cells) + " |" for cells in body]
        return "\n".join(lines) + "\n"
    if fmt != "table":
        raise ValueError(f"unknown format {fmt!r}")
    return format_table(titles, body, left=2)


def format_table(titles: list[str], body: list[list[str]], left: int = 1) -> str:
    """A plain-text table: the first ``left`` columns left-aligned, the others right-aligned,
    a rule under the titles."""
    widths = [max(len(t), *(len(c[x]) for c in body)) if body else len(t)
              for x, t in enumerate(titles)]
    align = [str.ljust if x < left else str.rjust for x in range(len(titles))]
    lines = ["  ".join(a(t, w) for a, t, w in zip(align, titles, widths))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(a(c, w) for a, c, w in zip(align, cells, widths)) for cells in body]
    return "\n".join(lines) + "\n"


def write_summary(command: str, rows: list[dict], directory) -> list[Path]:
    """Write ``summary.csv`` and ``summary.md`` into ``directory``; return their paths."""
    directory = Path(directory)
    paths = [directory / "summary.csv", directory / "summary.md"]
    paths[0].write_text(format_summary(command, rows, "csv"))
    paths[1].write_text(format_summary(command, rows, "markdown"))
    return paths
