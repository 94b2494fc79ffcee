"""The ``fibersct`` command line: the study (``states``, ``hybrid``), ``assign`` and ``synth``."""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import supervisor
from assignment import ASSIGNERS
from fibersct.metrics import summarize
from fibersct.report import format_summary, format_table, write_summary
from fibersct.results import ResultsDirectory, StudyError
from fibersct.runner import default_jobs, run_tasks, stopping_on_signals
from fibersct.scenarios import (
    DEFAULT_ASSIGNERS,
    FIELDS,
    FINAL_COLLISIONS,
    HybridStudy,
    StatesStudy,
)
from models.automata import MODELS
from models.geometry import PRESETS
from models.hybrid import APPROACHES, DEFAULT_ZONE_MM, DIRECTIONS
from supervisor import FormatError, ModelError, StateLimitError
from supervisor.budget import (
    ENVIRONMENT_VARIABLE,
    MEMORY_FRACTION,
    format_size,
    memory_budget,
    parse_size,
    set_memory_budget,
)
from supervisor.modular import synthesize

PAPER_SCENARIOS = 50
RESULTS_ROOT = "fibersct_results"
"""Where a command writes without --out: RESULTS_ROOT/<command>."""
PAPER_POPULATIONS = {"states": (7, 19, 37), "hybrid": (7, 37, 116, 487)}


def _synth(args: argparse.Namespace) -> int:
    if args.witness and (args.output or args.minimize):
        print("fibersct synth: error: --witness cannot be combined with --output or "
              "--minimize (past a limit the supervisor is not built)", file=sys.stderr)
        return 2
    plant_files, spec_files = _synth_files(args)
    plants = [supervisor.read_gen(p) for p in plant_files]
    specs = [supervisor.read_gen(s) for s in spec_files]
    started = time.perf_counter()
    result = synthesize(plants, specs, engine=args.engine, max_states=args.max_states,
                        max_nodes=args.max_nodes, max_seconds=args.max_seconds,
                        witness=args.witness)
    seconds = time.perf_counter() - started
    if result.status == "nonempty":
        return _print_row(_witnessed_row(args, result, seconds), args.format)
    if result.error is not None:
        raise result.error
    states, transitions = result.n_states, result.n_transitions
    nodes = result.n_nodes if args.engine == "symbolic" else None
    needs_explicit = (args.engine == "explicit" or args.output or args.minimize
                      or states <= args.check_limit)
    sup = result.to_explicit(max_states=args.max_states) if needs_explicit else None
    if args.minimize and sup is not None:
        sup = supervisor.minimize(sup)
        states, transitions = sup.n_states, sup.n_transitions
    row = {
        "plant": [str(p) for p in plant_files],
        "spec": [str(s) for s in spec_files],
        "engine": args.engine,
        "states": states,
        "transitions": transitions,
        "controllable": supervisor.is_controllable(plants, sup) if sup is not None else None,
        "nonblocking": supervisor.is_nonblocking(sup) if sup is not None else None,
        "empty": states == 0,
        "minimized": bool(args.minimize),
        "seconds": round(seconds, 6),
    }
    if nodes is not None:
        row["bdd_nodes"] = nodes
    if args.output and sup is not None:
        supervisor.write_gen(sup.renamed("supervisor"), args.output)
        row["output"] = str(args.output)
    return _print_row(row, args.format)


def _synth_files(args: argparse.Namespace) -> tuple[list[str], list[str]]:
    """The plant files and the spec files given to ``synth``, in order."""
    return [args.plant, *args.extra_plant], [args.spec, *args.extra_spec]


def _witnessed_row(args: argparse.Namespace, result, seconds: float) -> dict:
    """The row of a supervisor past a limit that a witness proved non-empty: no count, no
    file; the limit met and the witness (every part's, in turn)."""
    plant_files, spec_files = _synth_files(args)
    return {
        "plant": [str(p) for p in plant_files],
        "spec": [str(s) for s in spec_files],
        "engine": args.engine,
        "states": "unknown (past a limit)",
        "empty": False,
        "limit": str(result.error),
        "witness": [e for part in result.parts for e in (part.witness or [])],
        "seconds": round(seconds, 6),
    }


def _print_row(row: dict, format: str) -> int:
    if format == "json":
        print(json.dumps(row))
    else:
        width = max(len(k) for k in row)
        for key, value in row.items():
            value = ", ".join(value) if isinstance(value, list) else \
                "not checked (--check-limit)" if value is None else value
            print(f"{key:<{width}}  {value}")
    return 0




class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message (no usage block) and exit status 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _whole_number(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None


def _positive_int(text: str) -> int:
    value = _whole_number(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be at least 1")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{value} must be positive")
    return value


def _finite_float(text: str) -> float:
    value = _positive_float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{value} must be finite")
    return value


def _seed(text: str) -> int:
    value = _whole_number(text)
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"{value} must be in [0, 2^63) (numpy seeds are not "
                                         "negative)")
    return value


def _memory_size(text: str) -> int:
    try:
        return parse_size(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _add_memory_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--max-memory", type=_memory_size, metavar="SIZE",
                        help="memory budget of each state-space computation (4G, 512M; "
                             f"default {MEMORY_FRACTION:.0%}% of the memory available, here "
                             f"{format_size(memory_budget())}); past it the computation stops "
                             "with a state-limit error")


def _study_from(args: argparse.Namespace):
    command = args.command
    populations = args.populations or (PAPER_POPULATIONS[command] if args.paper else None)
    scenarios = args.scenarios or (PAPER_SCENARIOS if args.paper else None)
    if args.targets and not args.scenarios:
        scenarios = 1                       # a targets file is one field
    options = dict(assigners=tuple(args.assigners or
                                   (tuple(ASSIGNERS) if args.paper else DEFAULT_ASSIGNERS)),
                   seed=args.seed, targets_per_positioner=args.targets_per_positioner,
                   field=args.field, final_collisions=args.final_collisions,
                   spec=args.spec, layout=args.layout, targets=args.targets)
    if populations:
        options["populations"] = tuple(populations)
    if scenarios:
        options["scenarios"] = scenarios
    if command == "states":
        return StatesStudy(resolution_deg=args.resolution, model=args.model,
                           max_states=args.max_states, engine=args.engine,
                           max_nodes=args.max_nodes, planned_routes=args.planned_routes,
                           **options)
    return HybridStudy(t_max_s=args.t_max, priority_layer=not args.no_priorities,
                       direction=args.direction, approach=args.approach,
                       zone_mm=args.zone_mm, **options)


def _study(args: argparse.Namespace) -> int:
    try:
        study = _study_from(args)
    except ValueError as error:
        raise StudyError(str(error)) from None
    out = Path(args.out or f"{RESULTS_ROOT}/{args.command}")
    with ResultsDirectory(out, study.as_dict(), resume=args.resume, force=args.force) as store:
        return _run_study(args, study, store, out)


def _run_study(args, study, store: ResultsDirectory, out: Path) -> int:
    tasks = study.tasks()
    todo = [t for t in tasks if t.key not in store.done]
    quiet = args.format == "json" or not sys.stderr.isatty()
    from tqdm import tqdm

    progress = tqdm(total=len(tasks), initial=len(tasks) - len(todo), unit="task",
                    desc=f"fibersct {args.command}", disable=quiet, file=sys.stderr,
                    dynamic_ncols=True)

    def record(result: dict) -> None:
        store.append(result)
        progress.update()

    in_process = args.jobs <= 1 and args.scheduler is None
    try:
        with stopping_on_signals(raise_now=in_process) as stop:
            run_tasks(study, todo, record, jobs=args.jobs, scheduler=args.scheduler,
                      stop=stop)
    except KeyboardInterrupt as interrupt:
        progress.close()
        signum = getattr(interrupt, "signum", signal.SIGINT)
        how = "terminated" if signum == signal.SIGTERM else "interrupted"
        print(f"fibersct {args.command}: {how}; {len(store.done)} of {len(tasks)} tasks "
              f"are saved in {store.results_file}; rerun with --resume to finish",
              file=sys.stderr)
        return 128 + signum
    except StudyError:  # the run could not start (an unreachable scheduler): exit 2
        progress.close()
        raise
    except MemoryError:
        progress.close()
        print(f"fibersct {args.command}: error: a task ran out of memory outside the "
              f"supervisor's budget; {len(store.done)} of {len(tasks)} tasks are saved in "
              f"{store.results_file}; use fewer --jobs or smaller --populations",
              file=sys.stderr)
        return 2
    except Exception as error:  # a worker died or a task failed: what finished is saved
        progress.close()
        print(f"fibersct {args.command}: error: {type(error).__name__}: {error}; "
              f"{len(store.done)} of {len(tasks)} tasks are saved in {store.results_file}; "
              "rerun with --resume to continue", file=sys.stderr)
        return 1
    progress.close()
    return _report(args, study, store, tasks, out)


def _report(args, study, store: ResultsDirectory, tasks, out: Path) -> int:
    from fibersct.plots import plot_metric  # matplotlib: only when there is something to draw

    rows = summarize(args.command, [store.records[t.key] for t in tasks])
    files = write_summary(args.command, rows, out)
    if args.command == "states":
        files.append(plot_metric(rows, "states", out / "states.png",
                                 "coordination supervisor states", log=True))
    else:
        files.append(plot_metric(rows, "convergence_rate", out / "convergence.png",
                                 "convergence rate"))
        files.append(plot_metric(rows, "deadlocks", out / "deadlocks.png", "deadlocks"))
    sys.stdout.write(format_summary(args.command, rows, args.format))
    if args.format == "table":
        print(f"\n{len(tasks)} tasks in {store.results_file}; summary and plots: "
              + ", ".join(str(f) for f in files))
    return 0


def _assign(args: argparse.Namespace) -> int:
    from assignment import assign, assignment_metrics
    from assignment.metrics import final_pose_collisions
    from fibersct.plots import plot_assignments
    from models import FocalPlane, hex_focal_plane, random_targets
    from models.instrument import read_field, read_layout

    try:
        if args.layout:
            plane = read_layout(args.layout)
        else:
            plane = FocalPlane.from_csv(args.plane) if args.plane else hex_focal_plane(
                args.positioners)
        if args.targets:
            field = read_field(args.targets, plane)
        else:
            field = random_targets(plane, max(1, round(args.targets_per_positioner
                                                      * plane.n_positioners)), seed=args.seed)
    except ValueError as error:
        raise StudyError(str(error)) from None
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows, assignments, collisions = [], {}, {}
    for method in args.assigners or list(ASSIGNERS):
        started = time.perf_counter()
        try:
            a = assign(plane, field, method, seed=args.seed)
        except ValueError as error:
            raise StudyError(str(error)) from None
        seconds = time.perf_counter() - started
        assignments[method] = a
        collisions[method] = np.unique(final_pose_collisions(plane, a)).tolist()
        rows.append(dict(assigner=method, **assignment_metrics(plane, field, a).as_dict(),
                         seconds=round(seconds, 6)))
    figure = plot_assignments(plane, field, assignments, out / "assign.png", collisions)
    keys = ["assigner", "n_assigned", "completeness", "weighted_completeness",
            "mean_travel_mm", "spread_mm", "final_collisions", "seconds"]
    (out / "metrics.csv").write_text(format_summary("", rows, "csv"))
    if args.format == "json":
        sys.stdout.write(format_summary("", rows, "json"))
    elif args.format == "csv":
        sys.stdout.write(format_summary("", rows, "csv"))
    else:
        cells = [[f"{r[k]:.3f}" if isinstance(r[k], float) else str(r[k]) for k in keys]
                 for r in rows]
        sys.stdout.write(format_table(keys, cells, left=1))
        print(f"\n{plane.n_positioners} positioners, {len(field)} targets; figure: {figure}, "
              f"metrics: {out / 'metrics.csv'}")
    return 0


def _add_study_options(parser: argparse.ArgumentParser, command: str, defaults) -> None:
    parser.add_argument("--populations", type=_positive_int, nargs="+", metavar="N",
                        help=f"positioners per hexagonal patch (default "
                             f"{' '.join(map(str, defaults.populations))}; --paper: "
                             f"{' '.join(map(str, PAPER_POPULATIONS[command]))})")
    parser.add_argument("--scenarios", type=_positive_int, metavar="K",
                        help=f"random target fields per population (default "
                             f"{defaults.scenarios}; --paper: {PAPER_SCENARIOS})")
    parser.add_argument("--assigners", nargs="+", choices=list(ASSIGNERS), metavar="NAME",
                        help=f"assigners to compare, from {', '.join(ASSIGNERS)} (default "
                             f"{' '.join(DEFAULT_ASSIGNERS)}; --paper: all)")
    parser.add_argument("--seed", type=_seed, default=0,
                        help="seeds every field, assigner and simulation (default 0)")
    parser.add_argument("--targets-per-positioner", type=_finite_float, default=1.0,
                        metavar="X", help="targets in a field per positioner (default 1)")
    parser.add_argument("--field", choices=list(FIELDS), default=defaults.field,
                        help="target distribution: uniform over the workspaces, or clustered "
                             f"(Gaussian clusters over a uniform background; default "
                             f"{defaults.field})")
    parser.add_argument("--final-collisions", choices=FINAL_COLLISIONS,
                        default=defaults.final_collisions,
                        help="keep: coordinate the assignment as it is (the paper's "
                             "protocol); resolve: first keep the clear sub-assignment of "
                             "largest priority (parity flips, fewest drops) so that no final "
                             f"poses collide (default {defaults.final_collisions})")
    parser.add_argument("--spec", choices=list(PRESETS), default=defaults.spec,
                        help="positioner geometry: PAPER (the paper's Table 1), MOONS (as its "
                             "configuration defines it) or SDSS_V (default "
                             f"{defaults.spec})")
    parser.add_argument("--layout", metavar="FILE",
                        help="positioner centres from a MOONS configuration file (which brings "
                             "its own instrument: --spec does not change it) or a wok layout "
                             "CSV of the --spec geometry, instead of hexagonal patches (fixes "
                             "the population)")
    parser.add_argument("--targets", metavar="FILE",
                        help="the field from a file instead of random draws: a CSV (x_mm, "
                             "y_mm[, priority]) or an instrument target list; with "
                             "--scenarios 1")
    parser.add_argument("--jobs", type=_positive_int, default=default_jobs(), metavar="N",
                        help="worker processes (default: all cores, here "
                             f"{default_jobs()}; 1 runs in this process)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run the tasks on this Dask distributed scheduler "
                             "(tcp://host:8786) instead of local processes")
    parser.add_argument("--out", metavar="DIR",
                        help=f"results directory (default {RESULTS_ROOT}/{command}): "
                             "config.json, results.jsonl, summary.csv, summary.md, plots")
    parser.add_argument("--resume", action="store_true",
                        help="continue the run in --out (same options), skipping finished "
                             "tasks")
    parser.add_argument("--force", action="store_true",
                        help="discard the results already in --out and start over")
    parser.add_argument("--format", choices=["table", "csv", "json"], default="table",
                        help="summary on stdout: a table, CSV, or one JSON object per row")
    parser.add_argument("--paper", action="store_true",
                        help=f"the paper's protocol: {PAPER_SCENARIOS} scenarios, its "
                             "populations, every assigner (explicit options still win)")
    _add_memory_option(parser)
    parser.set_defaults(run=_study)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="fibersct",
        description="Supervisory control for robotic fiber positioners: the study of the "
                    "paper's comparisons (states, hybrid), target assignment (assign) and "
                    "generic supervisor synthesis from libFAUDES files (synth).")
    parser.add_argument("--version", action="version",
                        version=f"fibersct {supervisor.__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    states_defaults = StatesStudy()
    states = commands.add_parser(
        "states", help="coordination-supervisor state spaces per assigner (paper's Fig. 3)",
        description="For each population (a hexagonal patch) and scenario (a seeded random "
                    "field), assign targets with each assigner, synthesize the coordination "
                    "supervisor and record its exact size; end with a summary per population "
                    "and assigner and the plot states.png.")
    _add_study_options(states, "states", states_defaults)
    states.add_argument("--resolution", type=_finite_float,
                        default=states_defaults.resolution_deg, metavar="DEG",
                        help=f"waypoint resolution in degrees (default "
                             f"{states_defaults.resolution_deg:g})")
    states.add_argument("--model", choices=list(MODELS), default=states_defaults.model,
                        help="positioner automaton: the path to the target, the joint grid, "
                             "or routes (the straight line, alpha first, beta first; the "
                             f"supervisor chooses) (default {states_defaults.model})")
    states.add_argument("--max-states", type=_positive_int,
                        default=states_defaults.max_states, metavar="N",
                        help=f"explicit engine, per conflict component; past it the scenario "
                             f"is over_limit (default {states_defaults.max_states:,})")
    states.add_argument("--engine", choices=["auto", "explicit", "symbolic"],
                        default=states_defaults.engine,
                        help="explicit state lists, symbolic BDDs (dd.cudd), or auto: "
                             "symbolic for components past 10^6 plant states (default auto)")
    states.add_argument("--max-nodes", type=_positive_int, default=states_defaults.max_nodes,
                        metavar="N", help=f"symbolic engine: past this many BDD nodes the "
                                          f"scenario is over_limit (default "
                                          f"{states_defaults.max_nodes:,})")
    states.add_argument("--planned-routes", action="store_true",
                        help="with --model routes: where a pair blocks on the default routes, "
                             "add the reverse planner's path as a route for its positioners "
                             "and synthesize again")

    hybrid_defaults = HybridStudy()
    hybrid = commands.add_parser(
        "hybrid", help="hybrid coordination: convergence and deadlocks (paper's Figs. 1–2)",
        description="For each population and scenario, assign targets with each assigner and "
                    "simulate potential-field coordination with priorities; record the "
                    "convergence rate, deadlocks and collisions; end with a summary and the "
                    "plots convergence.png and deadlocks.png.")
    _add_study_options(hybrid, "hybrid", hybrid_defaults)
    hybrid.add_argument("--t-max", type=_finite_float, default=hybrid_defaults.t_max_s,
                        metavar="S", help=f"simulated seconds per run (default "
                                          f"{hybrid_defaults.t_max_s:g})")
    hybrid.add_argument("--no-priorities", action="store_true",
                        help="switch the priority layer off")
    hybrid.add_argument("--direction", choices=DIRECTIONS, default=hybrid_defaults.direction,
                        help="forward: the field drives each positioner from home to its "
                             "target (the paper's scheme); reverse: plan from the targets to "
                             "home and play it backwards; lattice: the lattice planner, also "
                             "backwards (nine joint moves per step, certified in continuous "
                             "time, retimed within the spec's acceleration limits; --approach "
                             "does not apply) (default "
                             f"{hybrid_defaults.direction})")
    _add_planner_options(hybrid)

    assign_cmd = commands.add_parser(
        "assign", help="assign one field with several assigners: metrics and a figure",
        description="Assign one target field on one focal plane with each assigner; print "
                    "the metrics and write DIR/assign.png and DIR/metrics.csv.")
    assign_cmd.add_argument("--positioners", type=_positive_int, default=37, metavar="N",
                            help="a hexagonal plane of N positioners (default 37)")
    assign_cmd.add_argument("--plane", metavar="CSV",
                            help="positioner centres from a CSV file (x_mm, y_mm) instead")
    assign_cmd.add_argument("--layout", metavar="FILE",
                            help="positioners (and their spec) from a MOONS configuration "
                                 "file or a wok layout CSV instead")
    assign_cmd.add_argument("--targets", metavar="FILE",
                            help="targets from a CSV file (x_mm, y_mm[, priority]) or an "
                                 "instrument target list (id r theta parity priority; its "
                                 "positions and priorities); default a seeded random field")
    assign_cmd.add_argument("--targets-per-positioner", type=_finite_float, default=1.0,
                            metavar="X", help="random field size per positioner (default 1)")
    assign_cmd.add_argument("--assigners", nargs="+", choices=list(ASSIGNERS), metavar="NAME",
                            help=f"from {', '.join(ASSIGNERS)} (default all)")
    assign_cmd.add_argument("--seed", type=_seed, default=0,
                            help="seeds the random field and the assigners (default 0)")
    assign_cmd.add_argument("--out", default=f"{RESULTS_ROOT}/assign", metavar="DIR")
    assign_cmd.add_argument("--format", choices=["table", "csv", "json"], default="table")
    assign_cmd.set_defaults(run=_assign)

    synth = commands.add_parser(
        "synth", help="synthesize a supervisor from libFAUDES .gen files",
        description="Compute supcon(plant, spec) from libFAUDES .gen files and print its "
                    "states, transitions, checks and seconds. Several plant or spec files are "
                    "composed on the fly.")
    synth.add_argument("plant", help="plant .gen file (Generator or System with +C+ flags)")
    synth.add_argument("spec", help="specification .gen file")
    synth.add_argument("--plant", dest="extra_plant", action="append", default=[],
                       metavar="FILE", help="a further plant component (repeatable)")
    synth.add_argument("--spec", dest="extra_spec", action="append", default=[],
                       metavar="FILE", help="a further specification component (repeatable)")
    synth.add_argument("-o", "--output", metavar="SUP.gen", help="write the supervisor here")
    synth.add_argument("--minimize", action="store_true",
                       help="minimize the supervisor before counting and writing it")
    synth.add_argument("--max-states", type=_positive_int, default=None, metavar="N",
                       help="stop with an error past this many composed states (default: "
                            "what the memory budget holds)")
    synth.add_argument("--max-nodes", type=_positive_int, default=None, metavar="N",
                       help="symbolic engine: stop with an error past this many BDD nodes "
                            "(default: what the memory budget holds)")
    synth.add_argument("--max-seconds", type=_positive_float, default=None, metavar="S",
                       help="symbolic engine: stop with an error after this many seconds "
                            "(default: none)")
    synth.add_argument("--witness", action="store_true",
                       help="past a limit, search for one string every supervisor accepts "
                            "(a witness): found, the supervisor is reported not empty, its "
                            "size unknown")
    _add_memory_option(synth)
    synth.add_argument("--engine", choices=["explicit", "symbolic"], default="explicit",
                       help="explicit state lists (default) or symbolic BDDs (dd.cudd)")
    synth.add_argument("--check-limit", type=_positive_int, default=1_000_000, metavar="N",
                       help="symbolic engine: check controllability and nonblocking on an "
                            "explicit copy only up to this many states (default 1,000,000)")
    synth.add_argument("--format", choices=["table", "json"], default="table")
    synth.set_defaults(run=_synth)

    plan = commands.add_parser(
        "plan", help="plan one observation from instrument files (MOONS configuration and "
                     "target list)",
        description="Read a fibre-positioner configuration file and a target list, plan the "
                    "motion of every positioner to its target with the hybrid planner, and "
                    "write plan.csv (one row per positioner: status, final fibre error) and "
                    "trajectory.csv (every frame, instrument angles). Formats: "
                    "docs/geometry.md.")
    plan.add_argument("configuration", help="configuration file (INS.POS… keys)")
    plan.add_argument("targets", help="target list: id r theta parity priority per line")
    plan.add_argument("--direction", choices=DIRECTIONS, default="reverse",
                      help="reverse (default): plan from the targets home and play it "
                           "backwards; forward: the field from home to the targets; "
                           "lattice: the lattice planner, backwards (SDSS-V robots: every "
                           "robot home on kaiju's fields, docs/hybrid.md)")
    plan.add_argument("--t-max", type=_finite_float, default=120.0, metavar="S",
                      help="simulated seconds (default 120)")
    plan.add_argument("--final-collisions", choices=FINAL_COLLISIONS, default="keep",
                      help="keep (default): plan the list as given, blocked positioners stay "
                           "home; resolve: first drop the fewest targets (lowest priority) "
                           "and flip parities so that no final poses collide")
    _add_planner_options(plan)
    plan.add_argument("--out", default=f"{RESULTS_ROOT}/plan", metavar="DIR")
    plan.add_argument("--format", choices=["table", "csv", "json"], default="table")
    plan.set_defaults(run=_plan)
    return parser


def _add_planner_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--approach", choices=APPROACHES, default=None,
                        help="the attraction's path: line (the straight joint line) or fold "
                             "(retract, rotate, extend); default line forward, fold in "
                             "reverse. SDSS-V robots plan best with line (docs/hybrid.md)")
    parser.add_argument("--zone-mm", type=_finite_float, default=DEFAULT_ZONE_MM,
                        metavar="MM", help="the priority layer's status zone: clearance "
                                           "above the collision distance within which a "
                                           "lower-ranked neighbour yields (default "
                                           f"{DEFAULT_ZONE_MM:g})")


def _plan(args: argparse.Namespace) -> int:
    import csv

    from fibersct.plan import PLAN_COLUMNS, plan_observation

    if not args.t_max > 0:
        raise StudyError(f"--t-max must be positive, got {args.t_max}")
    try:
        plan = plan_observation(args.configuration, args.targets, direction=args.direction,
                                t_max_s=args.t_max, final_collisions=args.final_collisions,
                                approach=args.approach, zone_mm=args.zone_mm)
    except ValueError as error:
        raise StudyError(str(error)) from None
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = plan.rows()
    with (out / "plan.csv").open("w", newline="") as handle:
        table = csv.DictWriter(handle, PLAN_COLUMNS)
        table.writeheader()
        table.writerows(rows)
    with (out / "trajectory.csv").open("w", newline="") as handle:
        frames = csv.writer(handle)
        frames.writerow(["time_s", "id", "alpha_deg", "beta_deg"])
        frames.writerows(plan.trajectory_rows())
    if args.format != "table":
        sys.stdout.write(format_summary("", rows, args.format))
        return 0
    cells = [["" if row[k] is None else str(row[k]) for k in PLAN_COLUMNS] for row in rows]
    sys.stdout.write(format_table(list(PLAN_COLUMNS), cells, left=1))
    result = plan.result
    reached = sum(row["status"] == "reached" for row in rows)
    errors = [row["fibre_error_um"] for row in rows if row["fibre_error_um"] is not None]
    print(f"\n{reached} of {len(plan.targets)} targets reached in {result.time_s:.2f} s "
          f"(tolerance {plan.configuration.spec.tolerance_mm * 1000:g} µm, largest fibre "
          f"error {max(errors, default=0):g} µm), {result.collisions} collisions; "
          f"{out / 'plan.csv'}, {out / 'trajectory.csv'}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if getattr(args, "max_memory", None):
        set_memory_budget(args.max_memory)
        os.environ[ENVIRONMENT_VARIABLE] = str(args.max_memory)  # for the worker processes
    try:
        return args.run(args)
    except (FormatError, ModelError, StateLimitError, StudyError, OSError) as error:
        print(f"fibersct {args.command}: error: {error}", file=sys.stderr)
        return 2
    except MemoryError:  # a last resort: the operations stop at the memory budget first
        print(f"fibersct {args.command}: error: out of memory (budget "
              f"{format_size(memory_budget())}); lower the problem's size or --max-memory",
              file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
