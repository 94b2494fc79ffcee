"""A catalogue of bad inputs, each with the error a user must get.

Every case is run in a scratch directory and gives an :class:`Outcome`: the exit status of
the ``fibersct`` command line (run in this process, so that an exception escaping ``main``
shows up as a traceback) or the exception type of an API call, and the first line of the
message. A case passes when the status is the expected one (2 for the command line, the
expected exception class for the API), the message holds the expected fragment (which names
the file and line, the option or the input at fault) and no traceback is printed.

Used by ``tests/study/test_bad_inputs.py`` (every case) and ``bench_reliability.py`` (the
table in docs/reliability.md).
"""

from __future__ import annotations

import io
import json
import math
import traceback
from collections.abc import Callable
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path

__all__ = ["CASES", "Case", "Outcome", "run_case"]

SPEC = """<Generator name="spec">
<Alphabet> a +C+ b </Alphabet>
<States> x y </States>
<TransRel>
x a y
y b x
</TransRel>
<InitStates> x </InitStates>
<MarkedStates> x </MarkedStates>
</Generator>
"""

PLANT = """<Generator name="plant">
<Alphabet>
a +C+ b
</Alphabet>
<States>
p q r
</States>
<TransRel>
p a q
q b p
q a r
</TransRel>
<InitStates>
p
</InitStates>
<MarkedStates>
p
</MarkedStates>
</Generator>
"""


@dataclass(frozen=True)
class Outcome:
    status: int | str        # exit status, or the exception class's name ("ok" if none)
    message: str             # the first line of the message
    traceback: bool          # an exception escaped: the user would see a traceback


@dataclass(frozen=True)
class Case:
    group: str               # "gen file", "option", "API", "results directory"
    name: str                # what is wrong
    expect: str              # a fragment the message must hold
    run: Callable[[Path], Outcome]
    status: int | str = 2    # the expected status

    def check(self, outcome: Outcome) -> bool:
        return (outcome.status == self.status and not outcome.traceback
                and self.expect in outcome.message)


def _first_line(text: str) -> str:
    lines = [line for line in text.strip().splitlines() if line.strip()]
    return lines[-1] if lines else ""


def cli(argv: list[str], scratch: Path) -> Outcome:
    """``fibersct *argv`` in this process, from ``scratch``."""
    import os

    from fibersct.cli import main

    err, here = io.StringIO(), os.getcwd()
    os.chdir(scratch)
    try:
        with redirect_stderr(err), redirect_stdout(io.StringIO()):
            try:
                status = main(argv)
            except SystemExit as stop:
                status = stop.code if isinstance(stop.code, int) else 2
            except BaseException:  # noqa: BLE001 - the user would see this traceback
                return Outcome("traceback", traceback.format_exc().splitlines()[-1], True)
    finally:
        os.chdir(here)
    text = err.getvalue()
    return Outcome(status, _first_line(text), "Traceback" in text)


def api(call: Callable[[], object]) -> Outcome:
    """The exception ``call()`` raises (its class name and message)."""
    try:
        call()
    except Exception as error:  # noqa: BLE001 - what is raised is the measurement
        return Outcome(type(error).__name__, str(error).splitlines()[0] if str(error) else "",
                       False)
    return Outcome("ok", "", False)


def _gen(text: str | bytes, expect: str, name: str, status: int = 2) -> Case:
    def run(scratch: Path) -> Outcome:
        bad = scratch / "bad.gen"
        bad.write_bytes(text if isinstance(text, bytes) else text.encode())
        (scratch / "spec.gen").write_text(SPEC)
        return cli(["synth", "bad.gen", "spec.gen"], scratch)
    return Case("gen file", name, expect, run, status)


def _edit(old: str, new: str) -> str:
    assert old in PLANT, old
    return PLANT.replace(old, new, 1)


GEN_CASES = [
    _gen("", "bad.gen:0: empty file", "empty file"),
    _gen("% only a comment\n", "bad.gen:0: empty file", "only a comment"),
    _gen("hello world\n", "bad.gen:1: expected <Generator>", "plain text"),
    _gen('{"events": []}\n', "bad.gen:1:", "a JSON file"),
    _gen(PLANT.replace("<Generator", "<Automaton").replace("</Generator>", "</Automaton>"),
         "bad.gen:1: expected <Generator>", "another root element"),
    _gen(PLANT.replace("</Generator>\n", ""), "bad.gen:", "no closing </Generator>"),
    _gen(PLANT + "<Generator>\n", "after </Generator>", "text after </Generator>"),
    _gen(_edit("<Alphabet>\na +C+ b\n</Alphabet>\n", ""), "missing section <Alphabet>",
         "no <Alphabet>"),
    _gen(_edit("<States>\np q r\n</States>\n", ""), "missing section <States>", "no <States>"),
    _gen(_edit("<TransRel>\np a q\nq b p\nq a r\n</TransRel>\n", ""),
         "missing section <TransRel>", "no <TransRel>"),
    _gen(_edit("<InitStates>\np\n</InitStates>\n", ""), "missing section <InitStates>",
         "no <InitStates>"),
    _gen(_edit("<MarkedStates>\np\n</MarkedStates>\n", ""), "missing section <MarkedStates>",
         "no <MarkedStates>"),
    _gen(_edit("<Alphabet>", "<Alfabet>"), "bad.gen:2: missing section <Alphabet>",
         "misspelt section"),
    _gen(_edit("a +C+ b\n", "a +C+ b <Extra>\n"), "bad.gen:3: unexpected <Extra>",
         "a section inside <Alphabet>"),
    _gen(_edit("a +C+ b\n", "a +C+ b a\n"), "bad.gen:3: event 'a' declared twice",
         "an event declared twice"),
    _gen(_edit("a +C+ b\n", "+C+ a b\n"), "bad.gen:3: flags +C+ before any event",
         "flags before any event"),
    _gen(_edit("a +C+ b\n", "a +C+ +c+ b\n"), "bad.gen:3: event 'a' has a second attribute",
         "two attribute tokens on one event"),
    _gen(_edit("a +C+ b\n", "a +C+ b >\n"), "bad.gen:3:", "a stray character in <Alphabet>"),
    _gen(_edit("p q r\n", "p q r q\n"), "bad.gen:6: state 'q' declared twice",
         "a state declared twice"),
    _gen(_edit("p q r\n", "p#1 q#1 r\n"), "bad.gen:6: state index 1 declared twice",
         "two states with one index (p#1 q#1)"),
    _gen(_edit("p q r\n", "p q r 7 7\n"), "bad.gen:6: state index 7 declared twice",
         "an index declared twice"),
    _gen(_edit("p q r\n", "p#x q r\n"), "bad.gen:6: malformed state 'p#x'",
         "a non-numeric explicit index"),
    _gen(_edit("p q r\n", "p q r <Consecutive> 4 </Consecutive>\n"),
         "bad.gen:6: malformed <Consecutive>", "a range of one number"),
    _gen(_edit("p q r\n", "p q r <Consecutive> 9 5 </Consecutive>\n"),
         "bad.gen:6: malformed <Consecutive>", "a reversed range"),
    _gen(_edit("p q r\n", "p q r <Consecutive> 4 6\n"), "bad.gen:", "an unclosed range"),
    _gen(_edit("p q r\n", "p q r <Consecutive> 2 5 </Consecutive>\n"),
         "bad.gen:6: state index 2 declared twice", "a range over declared indices"),
    _gen(_edit("p q r\n", "p q r <Consecutive> 10 1000000000000 </Consecutive>\n"),
         "read_gen stopped at", "a range of 10^12 states"),
    _gen(_edit("p a q\n", "zz a q\n"), "bad.gen:9: transition refers to undeclared state 'zz'",
         "a transition from an undeclared state"),
    _gen(_edit("p a q\n", "p a zz\n"), "bad.gen:9: transition refers to undeclared state 'zz'",
         "a transition to an undeclared state"),
    _gen(_edit("p a q\n", "p a 99\n"), "bad.gen:9: transition refers to undeclared state '99'",
         "an undeclared index in a transition"),
    _gen(_edit("p a q\n", "p c q\n"), "bad.gen:9: transition uses undeclared event 'c'",
         "an undeclared event"),
    _gen(_edit("p a q\n", "p a\n"), "triples", "a transition of two tokens"),
    _gen(_edit("q a r\n", "q a r\np a r\n"), "nondeterministic: state 'p'",
         "two transitions on one event"),
    _gen(_edit("<InitStates>\np\n", "<InitStates>\nzz\n"),
         "<InitStates> refers to undeclared state 'zz'", "an undeclared initial state"),
    _gen(_edit("<MarkedStates>\np\n", "<MarkedStates>\nzz\n"),
         "<MarkedStates> refers to undeclared state 'zz'", "an undeclared marked state"),
    _gen(_edit("<InitStates>\np\n", "<InitStates>\np q\n"), "several initial states",
         "two initial states"),
    _gen(_edit("p q r\n", 'p "q r\n'), "bad.gen:", "an unterminated string"),
    _gen(_edit("<States>", "<States"), "bad.gen:", "an unterminated tag"),
    _gen(_edit("p q r\n", "p q r </Alphabet>\n"), "bad.gen:6: unexpected <Alphabet>",
         "a stray closing tag"),
    _gen(_edit("<TransRel>\n", "<TransRel>\n<TransRel>\n"), "bad.gen:9: unexpected <TransRel>",
         "a nested section"),
    _gen(PLANT.encode().replace(b"p q r", b"p q \xff\xfe"), "bad.gen:6: not UTF-8 text",
         "a non-UTF-8 byte"),
    _gen(b"\x00\x01\x02\x89PNG\r\n", "bad.gen:", "a binary file"),
    # a plant event outside the spec's alphabet is allowed (the spec does not constrain it)
    _gen(_edit("a +C+ b\n", "a +C+ b c\n").replace("p a q", "p c q"), "",
         "a plant event the spec lacks (allowed)", status=0),
    _gen(_edit("a +C+ b\n", "a b\n"), "controllable", "controllability that disagrees with "
         "the spec"),
    _gen('<Generator name="x"/>\n', "bad.gen:1:", "an empty element as the file"),
]


def _missing_file(scratch: Path) -> Outcome:
    (scratch / "spec.gen").write_text(SPEC)
    return cli(["synth", "missing.gen", "spec.gen"], scratch)


def _directory_as_file(scratch: Path) -> Outcome:
    (scratch / "spec.gen").write_text(SPEC)
    (scratch / "folder.gen").mkdir()
    return cli(["synth", "folder.gen", "spec.gen"], scratch)


def _option(argv: list[str], expect: str, name: str) -> Case:
    return Case("option", name, expect, lambda scratch: cli(argv, scratch))


STUDY = ["--populations", "2", "--scenarios", "1", "--assigners", "oas"]

OPTION_CASES = [
    Case("gen file", "a file that does not exist", "missing.gen", _missing_file),
    Case("gen file", "a directory instead of a file", "folder.gen", _directory_as_file),
    _option(["hybrid", *STUDY, "--t-max", "inf"], "--t-max: inf must be finite",
            "hybrid --t-max inf"),
    _option(["hybrid", *STUDY, "--t-max", "nan"], "--t-max: nan must be positive",
            "hybrid --t-max nan"),
    _option(["states", *STUDY, "--targets-per-positioner", "inf"],
            "--targets-per-positioner: inf must be finite", "--targets-per-positioner inf"),
    _option(["hybrid", *STUDY, "--seed", "-5"], "--seed: -5 must be in [0, 2^63)",
            "hybrid --seed -5"),
    _option(["assign", "--seed", "1.5"], "--seed: '1.5' is not a whole number",
            "assign --seed 1.5"),
    _option(["synth", "a.gen", "b.gen", "--max-states", "-5"],
            "--max-states: -5 must be at least 1", "synth --max-states -5"),
    _option(["synth", "a.gen", "b.gen", "--max-memory", "lots"],
            "--max-memory: 'lots' is not a memory size", "synth --max-memory lots"),
    _option(["states", *STUDY, "--max-memory", "0"], "--max-memory: '0' is not a positive",
            "states --max-memory 0"),
    _option(["states", "--populations", "100000000", "--scenarios", "1"],
            "populations: the number of positioners must be in [1, 100,000]",
            "--populations 100000000"),
    _option(["states", *STUDY, "--targets-per-positioner", "1e9"],
            "1e+09 × 2 positioners is more than 10,000,000 targets",
            "--targets-per-positioner 1e9"),
    _option(["states", "--populations", "0"], "--populations: 0 must be at least 1",
            "--populations 0"),
    _option(["states", "--scenarios", "0"], "--scenarios: 0 must be at least 1",
            "--scenarios 0"),
    _option(["states", "--assigners", "best"], "--assigners: invalid choice: 'best'",
            "an unknown assigner"),
    _option(["states", *STUDY, "--resolution", "400"], "resolution must be in (0, 360)",
            "--resolution 400"),
    _option(["states", "--jobs", "0"], "--jobs: 0 must be at least 1", "--jobs 0"),
    _option(["states", "--model", "spline"], "--model: invalid choice: 'spline'",
            "an unknown model"),
    _option(["hybrid", *STUDY, "--scheduler", "tcp://127.0.0.1:9"],
            "cannot reach the Dask scheduler at tcp://127.0.0.1:9",
            "an unreachable --scheduler"),
    _option(["assign", "--plane", "nowhere.csv"], "nowhere.csv", "a missing --plane file"),
    _option(["frobnicate"], "invalid choice: 'frobnicate'", "an unknown command"),
]


def _out_is_a_file(scratch: Path) -> Outcome:
    (scratch / "taken").write_text("x")
    return cli(["states", *STUDY, "--out", "taken"], scratch)


def _resume_other(scratch: Path) -> Outcome:
    cli(["states", *STUDY, "--out", "run", "--jobs", "1"], scratch)
    return cli(["states", *STUDY, "--seed", "3", "--out", "run", "--resume"], scratch)


def _again_without_resume(scratch: Path) -> Outcome:
    cli(["states", *STUDY, "--out", "run", "--jobs", "1"], scratch)
    return cli(["states", *STUDY, "--out", "run"], scratch)


def _damaged(data: bytes) -> Callable[[Path], Outcome]:
    def run(scratch: Path) -> Outcome:
        cli(["states", *STUDY, "--out", "run", "--jobs", "1"], scratch)
        results = scratch / "run" / "results.jsonl"
        results.write_bytes(data + results.read_bytes())
        return cli(["states", *STUDY, "--out", "run", "--resume"], scratch)
    return run


def _bad_config(scratch: Path) -> Outcome:
    cli(["states", *STUDY, "--out", "run", "--jobs", "1"], scratch)
    (scratch / "run" / "config.json").write_text("{not json")
    return cli(["states", *STUDY, "--out", "run", "--resume"], scratch)


DIRECTORY_CASES = [
    Case("results directory", "--out is a file", "taken exists and is not a directory",
         _out_is_a_file),
    Case("results directory", "--resume with other options", "seed differ", _resume_other),
    Case("results directory", "a second run without --resume", "already holds results",
         _again_without_resume),
    Case("results directory", "a non-UTF-8 byte in results.jsonl",
         "results.jsonl:1: not UTF-8 text", _damaged(b'{"population": "\xff"}\n')),
    Case("results directory", "a garbage line in results.jsonl",
         "results.jsonl:1: not a result record", _damaged(b"garbage\n")),
    Case("results directory", "a damaged config.json", "config.json:1: not a configuration",
         _bad_config),
]


CONFIG = """INS.POS.LENGTH1 8.0;
INS.POS14.RFOCAL 43.7478;
INS.POS14.THFOCAL 180.0;
INS.POS15.RFOCAL 50.5147;
INS.POS15.THFOCAL 210.0;
"""
TARGETS = "14 45.0 185.0 R 1\n15 52.0 205.0 L 2\n"


def _plan(config: str, targets: str, *extra: str) -> Callable[[Path], Outcome]:
    def run(scratch: Path) -> Outcome:
        (scratch / "plane.cfg").write_text(config)
        (scratch / "list.txt").write_text(targets)
        return cli(["plan", "plane.cfg", "list.txt", "--out", "out", *extra], scratch)
    return run


def _layout(text: str, name: str = "wok.csv") -> Callable[[Path], Outcome]:
    def run(scratch: Path) -> Outcome:
        (scratch / name).write_text(text)
        return cli(["hybrid", *STUDY, "--layout", name, "--out", "run"], scratch)
    return run


INSTRUMENT_CASES = [
    Case("instrument file", "a configuration value that is not a number",
         "plane.cfg:2: INS.POS14.RFOCAL: 'far' is not a number",
         _plan(CONFIG.replace("43.7478", "far"), TARGETS)),
    Case("instrument file", "a configuration key given twice",
         "plane.cfg:6: INS.POS.LENGTH1 is given again (first on line 1)",
         _plan(CONFIG + "INS.POS.LENGTH1 9.0;\n", TARGETS)),
    Case("instrument file", "an unknown positioner parameter",
         "plane.cfg:6: unknown positioner parameter INS.POS14.COLOUR",
         _plan(CONFIG + "INS.POS14.COLOUR 3;\n", TARGETS)),
    Case("instrument file", "a positioner without THFOCAL",
         "plane.cfg:6: positioner 16 has no INS.POS16.THFOCAL",
         _plan(CONFIG + "INS.POS16.RFOCAL 25.0;\n", TARGETS)),
    Case("instrument file", "a target for an unknown positioner",
         "list.txt:2: no positioner has id 99", _plan(CONFIG, "14 45.0 185.0 R 1\n99 1 2 L 1\n")),
    Case("instrument file", "a parity that is neither R nor L",
         "list.txt:1: parity 'X' is not R or L", _plan(CONFIG, "14 45.0 185.0 X 1\n")),
    Case("instrument file", "a target for a locked positioner", "positioner 15 is locked",
         _plan(CONFIG + 'INS.POS15.LOCK "T";\n', TARGETS)),
    Case("instrument file", "a wok layout with a bad coordinate", "wok.csv:3: bad coordinates",
         _layout("positioner_id,x_wok,y_wok\n1,0,0\n2,abc,0\n")),
    Case("instrument file", "a wok layout without coordinates", "wok.csv: missing columns",
         _layout("id,u,v\n1,0,0\n")),
]


def _api(name: str, call: Callable[[], object], error: str, expect: str) -> Case:
    return Case("API", name, expect, lambda scratch: api(call), status=error)


def _api_cases() -> list[Case]:
    from dataclasses import replace

    import numpy as np

    import supervisor
    from assignment import Assignment
    from fibersct.scenarios import HybridStudy, StatesStudy
    from models import Targets, hex_focal_plane, random_targets
    from models.hybrid import simulate

    plane = hex_focal_plane(2)
    nobody = Assignment.from_pairs(plane, Targets(np.zeros((0, 2))), [])
    one = Assignment.from_pairs(plane, Targets([[0.0, 20.0]]), [(0, 0)])
    nan_pose = replace(one, poses=np.where([[False, True], [False, False]], math.nan,
                                           one.poses))
    machine = supervisor.Automaton.from_transitions([(0, "a", 1), (1, "b", 0)], 0, [0], ["a"])
    other = supervisor.Automaton.from_transitions([(0, "c", 1), (1, "d", 0)], 0, [0], ["c"])
    build = supervisor.Automaton.from_transitions
    return [
        _api('from_transitions(controllable="ab")',
             lambda: build([(0, "a", 1), (1, "b", 0)], 0, [0], controllable="ab"),
             "ModelError", "controllable='ab' is a string"),
        _api('from_transitions(marked="0")', lambda: build([(0, "a", 1)], 0, "0"),
             "ModelError", "marked='0' is a string"),
        _api("sync(max_states=-5)", lambda: supervisor.sync(machine, max_states=-5),
             "ValueError", "max_states must be a whole number"),
        _api("supcon past max_states", lambda: supervisor.supcon([machine, other], [],
                                                                 max_states=2),
             "StateLimitError", "supcon stopped at 3 states (max_states=2)"),
        _api('set_memory_budget("lots")', lambda: supervisor.budget.set_memory_budget("lots"),
             "ValueError", "'lots' is not a memory size"),
        _api("simulate(tolerance_mm=nan)", lambda: simulate(plane, nobody,
                                                            tolerance_mm=math.nan),
             "ValueError", "tolerance_mm must be a positive finite number"),
        _api("simulate(dt=-1)", lambda: simulate(plane, nobody, dt=-1), "ValueError",
             "dt must be a positive finite number"),
        _api("simulate with a NaN target pose", lambda: simulate(plane, nan_pose, t_max=1),
             "ValueError", "positioners [0] have non-finite target poses"),
        _api("hex_focal_plane(2.5)",
             lambda: hex_focal_plane(2.5),  # type: ignore[arg-type]
             "ValueError", "must be a whole number, got 2.5"),
        _api("hex_focal_plane('7')",
             lambda: hex_focal_plane("7"),  # type: ignore[arg-type]
             "ValueError", "must be a whole number, got '7'"),
        _api("hex_focal_plane(10**8)", lambda: hex_focal_plane(10**8), "ValueError",
             "must be in [1, 100,000]"),
        _api("random_targets(plane, 2.5)",
             lambda: random_targets(plane, 2.5),  # type: ignore[arg-type]
             "ValueError", "must be a whole number of targets, got 2.5"),
        _api("StatesStudy(seed=-1)", lambda: StatesStudy(seed=-1), "ValueError",
             "seed must be a whole number"),
        _api("HybridStudy(t_max_s=inf)", lambda: HybridStudy(t_max_s=math.inf), "ValueError",
             "t_max must be positive finite"),
        _api("read_gen of a missing file", lambda: supervisor.read_gen("/nonexistent.gen"),
             "FileNotFoundError", "/nonexistent.gen"),
        _api("from_json of another document", lambda: supervisor.from_json(json.dumps({})),
             "ModelError", "not a"),
    ]


CASES: list[Case] = [*GEN_CASES, *OPTION_CASES, *DIRECTORY_CASES, *INSTRUMENT_CASES,
                     *_api_cases()]


def run_case(case: Case, scratch: Path) -> Outcome:
    """Run ``case`` in ``scratch`` (an empty directory)."""
    return case.run(scratch)
