"""Summary statistics of a study: one row per population × assigner.

Every row has ``population``, ``assigner``, ``scenarios`` and, per metric, ``<metric>_median``,
``<metric>_mean``, ``<metric>_p10`` and ``<metric>_p90``:

- both: ``assigned`` (targets the assigner gave) and ``coordinated`` (those kept for
  coordination: all of them with ``--final-collisions keep``, the clear subset with
  ``resolve``), over all scenarios;
- ``states``: metrics ``states``, ``transitions``, ``largest_component``, ``modular_states``,
  ``reduced_states`` (over the scenarios whose supervisor exists, status ``ok``, and for
  ``reduced_states`` was reduced; their median and percentiles are taken on a log scale, the
  mean is the arithmetic mean, the paper's average) and
  ``synthesis_seconds`` (over all scenarios); status counts ``status_ok``, ``status_empty``,
  ``status_over_limit``, ``status_nonempty`` (past a limit, with a complete coordination
  found: a supervisor that exists, of unknown size).
- ``hybrid``: ``converged`` (positioners at their targets), ``convergence_rate`` (converged
  over the positioners coordinated),
  ``convergence_of_assigned`` (converged over the positioners the assigner gave a target; the
  same unless final collisions were resolved first), ``deadlocks``, ``collisions`` over all
  scenarios (records written before a metric existed are left out of its statistics).

A statistic without any value (no scenario ``ok``) is ``None``.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

__all__ = ["LOG_METRICS", "METRICS", "STATUSES", "summarize"]

METRICS = {
    "states": ("assigned", "coordinated", "states", "transitions", "largest_component",
               "modular_states", "reduced_states", "synthesis_seconds"),
    "hybrid": ("assigned", "coordinated", "converged", "convergence_rate",
               "convergence_of_assigned", "deadlocks", "collisions"),
}
LOG_METRICS = frozenset({"states", "transitions", "largest_component", "modular_states",
                         "reduced_states"})
STATUSES = ("ok", "empty", "over_limit", "nonempty")


def _statistics(values: list, log: bool) -> dict:
    if not values:
        return dict(median=None, mean=None, p10=None, p90=None)
    data = np.array([float(v) for v in values])
    mean = float(math.fsum(data) / data.size)
    if log:
        logs = np.log10(data)
        median, p10, p90 = (float(10 ** np.percentile(logs, q)) for q in (50, 10, 90))
    else:
        median, p10, p90 = (float(np.percentile(data, q)) for q in (50, 10, 90))
    return dict(median=median, mean=mean, p10=p10, p90=p90)


def summarize(command: str, records) -> list[dict]:
    """Summary rows of ``records`` (dicts from a study's tasks), sorted by population and
    assigner (in the order the assigners first appear).

    Examples
    --------
    >>> rows = summarize("hybrid", [
    ...     dict(population=7, assigner="oas", convergence_rate=0.5, deadlocks=1, collisions=0),
    ...     dict(population=7, assigner="oas", convergence_rate=1.0, deadlocks=3, collisions=0)])
    >>> rows[0]["scenarios"], rows[0]["convergence_rate_median"], rows[0]["deadlocks_mean"]
    (2, 0.75, 2.0)
    """
    groups: dict[tuple, list[dict]] = defaultdict(list)
    order: dict[str, int] = {}
    for record in records:
        groups[(record["population"], record["assigner"])].append(record)
        order.setdefault(record["assigner"], len(order))
    rows = []
    for population, assigner in sorted(groups, key=lambda k: (k[0], order[k[1]])):
        group = groups[(population, assigner)]
        row = dict(population=population, assigner=assigner, scenarios=len(group))
        for metric in METRICS[command]:
            if metric in LOG_METRICS:
                values = [r[metric] for r in group
                          if r["status"] == "ok" and r.get(metric, 0) > 0]
            else:
                values = [r[metric] for r in group if r.get(metric) is not None]
            for name, value in _statistics(values, metric in LOG_METRICS).items():
                row[f"{metric}_{name}"] = value
        if command == "states":
            for status in STATUSES:
                row[f"status_{status}"] = sum(r["status"] == status for r in group)
        rows.append(row)
    return rows
