"""Lexicographic 0–1 packing: the exact solver behind the collision-aware assigner.

A :class:`Packing` is a problem over binary variables ``x``:

- *cliques*: sets of variables of which at most one is 1 (``Σ x ≤ 1``);
- *implications*: ``x_a ≤ Σ_{b ∈ B} x_b`` (``a`` needs one of ``B``);
- two objectives, in order: maximize ``Σ weight · x`` (integers), then minimize
  ``Σ cost · x`` (integers) among the maximizers.

:func:`solve` solves it in two stages with one of two backends, HiGHS through
``scipy.optimize.milp`` (``"highs"``) or OR-Tools CP-SAT (``"cpsat"``), each stage within a
time limit. It never raises for the limit: the best solution found is returned with the
proven bound of the first objective, so the caller can report the gap. All zeros is always
feasible, so there is always a solution.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

__all__ = ["SOLVERS", "Packing", "PackingSolution", "check_solver", "solve"]

SOLVERS = ("highs", "cpsat")
"""The backends: HiGHS (``scipy.optimize.milp``) and OR-Tools CP-SAT (the extra
``fibersct[cpsat]``)."""


@dataclass(frozen=True)
class Packing:
    """A lexicographic 0–1 packing problem (see the module docstring).

    ``cliques`` and the ``B`` of each implication are int arrays of variable indices;
    ``implications`` is a list of ``(a, B)`` with ``B`` non-empty.
    """

    weight: np.ndarray
    cost: np.ndarray
    cliques: list
    implications: list

    @property
    def n(self) -> int:
        return int(self.weight.size)


@dataclass(frozen=True)
class PackingSolution:
    """The chosen variables and what is proven about them.

    ``value`` is the first objective of ``x``, ``bound`` a proven upper bound of it
    (``bound == value``: proven optimal); ``cost`` the second objective of ``x``;
    ``cost_optimal`` whether it is proven least among the first objective's maximizers.
    """

    x: np.ndarray
    value: int
    bound: int
    cost: int
    cost_optimal: bool
    seconds: float

    @property
    def optimal(self) -> bool:
        return self.value == self.bound


def check_solver(solver: str, time_limit_s: float) -> None:
    """ValueError naming an unknown backend or a time limit that is not positive."""
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; choose one of {', '.join(SOLVERS)}")
    if not time_limit_s > 0:
        raise ValueError(f"the time limit must be positive seconds, got {time_limit_s!r}")


def solve(problem: Packing, *, solver: str = "highs", time_limit_s: float = 10.0
          ) -> PackingSolution:
    """Solve ``problem``: first objective, then second, each stage within ``time_limit_s``.

    Examples
    --------
    Three variables, 0 and 1 exclusive, 2 needs 0; weights 2, 3, 2:

    >>> p = Packing(np.array([2, 3, 2]), np.array([5, 1, 1]), [np.array([0, 1])],
    ...             [(2, np.array([0]))])
    >>> s = solve(p, solver="highs")
    >>> s.x.tolist(), s.value, s.optimal
    ([1, 0, 1], 4, True)
    """
    check_solver(solver, time_limit_s)
    started = time.perf_counter()
    run = _cpsat if solver == "cpsat" else _highs
    x, bound, _ = run(problem, time_limit_s, None)
    value = int(problem.weight @ x)
    cost_optimal = False
    if value == bound and problem.n:          # the travel stage only among proven maximizers
        better, _, proven = run(problem, time_limit_s, (value, x))
        if int(problem.weight @ better) == value:
            x, cost_optimal = better, proven
    return PackingSolution(x=x, value=int(problem.weight @ x), bound=max(bound, value),
                           cost=int(problem.cost @ x), cost_optimal=cost_optimal,
                           seconds=time.perf_counter() - started)


def _nothing_found(problem: Packing, fixed):
    """What a stage returns when its backend found no solution in time: all zeros (or the
    first stage's solution) and the trivial bound."""
    if fixed is not None:
        return fixed[1], fixed[0], False
    return np.zeros(problem.n, dtype=np.int64), int(np.maximum(problem.weight, 0).sum()), False


def _cpsat(problem: Packing, time_limit_s: float, fixed):
    try:
        from ortools.sat.python import cp_model
    except ImportError as error:
        raise ImportError("solver='cpsat' needs OR-Tools: pip install ortools (or "
                          "fibersct[cpsat]); solver='highs' needs nothing more") from error

    model = cp_model.CpModel()
    x = [model.new_bool_var(f"x{i}") for i in range(problem.n)]
    for clique in problem.cliques:
        model.add_at_most_one(x[i] for i in clique.tolist())
    for a, needed in problem.implications:
        model.add_bool_or([x[b] for b in needed.tolist()] + [~x[a]])
    weight = problem.weight.tolist()
    if fixed is None:
        model.maximize(sum(w * v for w, v in zip(weight, x)))
    else:
        value, hint = fixed
        model.add(sum(w * v for w, v in zip(weight, x)) >= value)
        for v, h in zip(x, hint.tolist()):
            model.add_hint(v, bool(h))
        model.minimize(sum(c * v for c, v in zip(problem.cost.tolist(), x)))
    engine = cp_model.CpSolver()
    engine.parameters.max_time_in_seconds = float(time_limit_s)
    engine.parameters.num_workers = 1           # deterministic: same problem, same answer
    engine.parameters.random_seed = 0
    status = engine.solve(model)
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return _nothing_found(problem, fixed)
    chosen = np.array([engine.value(v) for v in x], dtype=np.int64)
    proven = status == cp_model.OPTIMAL
    if fixed is not None:
        return chosen, fixed[0], proven
    return chosen, int(np.floor(engine.best_objective_bound + 1e-6)), proven


def _highs(problem: Packing, time_limit_s: float, fixed):
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import coo_matrix

    rows: list = []
    cols: list = []
    data: list = []
    upper: list[float] = []
    for clique in problem.cliques:
        rows.append(np.full(clique.size, len(upper)))
        cols.append(clique)
        data.append(np.ones(clique.size))
        upper.append(1.0)
    for a, needed in problem.implications:
        rows.append(np.full(needed.size + 1, len(upper)))
        cols.append(np.concatenate([[a], needed]))
        data.append(np.concatenate([[1.0], -np.ones(needed.size)]))
        upper.append(0.0)
    lower: list[float] = [-np.inf] * len(upper)
    if fixed is not None:                        # the first objective held at its optimum
        rows.append(np.full(problem.n, len(upper)))
        cols.append(np.arange(problem.n))
        data.append(problem.weight.astype(float))
        lower.append(fixed[0] - 0.5)
        upper.append(np.inf)
    constraints = []
    if upper:
        matrix = coo_matrix((np.concatenate(data), (np.concatenate(rows),
                                                    np.concatenate(cols))),
                            shape=(len(upper), problem.n)).tocsr()
        constraints.append(LinearConstraint(matrix, lower, upper))
    objective = -problem.weight.astype(float) if fixed is None else problem.cost.astype(float)
    result = milp(objective, integrality=np.ones(problem.n), bounds=Bounds(0, 1),
                  constraints=constraints,
                  options=dict(time_limit=float(time_limit_s), mip_rel_gap=0.0,
                               presolve=True))
    if result.x is None:
        return _nothing_found(problem, fixed)
    chosen = np.round(result.x).astype(np.int64)
    proven = result.status == 0
    if fixed is not None:
        return chosen, fixed[0], proven
    if proven:
        return chosen, int(problem.weight @ chosen), True
    dual = getattr(result, "mip_dual_bound", None)
    bound = int(np.floor(-dual + 1e-6)) if dual is not None and np.isfinite(dual) \
        else int(np.maximum(problem.weight, 0).sum())
    return chosen, bound, False
