"""``fibersct synth`` on the example files shipped in the repository."""

import json
import subprocess
import sys
from pathlib import Path

from fibersct.cli import main
from supervisor import read_gen

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_synth_small_factory_prints_tct_counts(capsys):
    assert main(["synth", str(EXAMPLES / "small_factory_plant.gen"),
                 str(EXAMPLES / "small_factory_spec.gen"), "--format", "json"]) == 0
    row = json.loads(capsys.readouterr().out)
    assert (row["states"], row["transitions"]) == (6, 8)
    assert row["controllable"] and row["nonblocking"] and not row["empty"]


def test_synth_transfer_line_from_component_files_writes_the_supervisor(tmp_path, capsys):
    out = tmp_path / "sup.gen"
    args = ["synth", str(EXAMPLES / "transfer_line_M1.gen"), str(EXAMPLES / "transfer_line_E1.gen"),
            "--plant", str(EXAMPLES / "transfer_line_M2.gen"),
            "--plant", str(EXAMPLES / "transfer_line_M3.gen"),
            "--spec", str(EXAMPLES / "transfer_line_E2.gen"), "-o", str(out)]
    assert main(args) == 0
    table = capsys.readouterr().out
    assert "states        60" in table and "transitions   155" in table
    sup = read_gen(out)
    assert (sup.n_states, sup.n_transitions) == (60, 155)


def test_synth_reports_a_malformed_file_with_its_line(tmp_path, capsys):
    broken = tmp_path / "broken.gen"
    broken.write_text((EXAMPLES / "small_factory_spec.gen").read_text().replace(
        "<TransRel>", "<TransRel>\n1 nosuchevent 2"))
    assert main(["synth", str(EXAMPLES / "small_factory_plant.gen"), str(broken)]) == 2
    error = capsys.readouterr().err
    assert f"{broken}:13:" in error and "undeclared event 'nosuchevent'" in error


def test_console_script_help_lists_synth():
    result = subprocess.run([sys.executable, "-m", "fibersct.cli", "--help"],
                            capture_output=True, text=True, check=True)
    assert "synth" in result.stdout


def test_synth_symbolic_engine_gives_the_explicit_supervisor(tmp_path, capsys):
    import pytest

    pytest.importorskip("dd.cudd")
    args = ["synth", str(EXAMPLES / "transfer_line_M1.gen"), str(EXAMPLES / "transfer_line_E1.gen"),
            "--plant", str(EXAMPLES / "transfer_line_M2.gen"),
            "--plant", str(EXAMPLES / "transfer_line_M3.gen"),
            "--spec", str(EXAMPLES / "transfer_line_E2.gen"), "--format", "json"]
    assert main([*args, "--engine", "symbolic", "-o", str(tmp_path / "sym.gen")]) == 0
    row = json.loads(capsys.readouterr().out)
    assert (row["states"], row["transitions"], row["engine"]) == (60, 155, "symbolic")
    assert row["controllable"] and row["nonblocking"] and row["bdd_nodes"] > 0
    assert main([*args, "-o", str(tmp_path / "exp.gen")]) == 0
    from supervisor import language_equal
    assert language_equal(read_gen(tmp_path / "sym.gen"), read_gen(tmp_path / "exp.gen"))


def test_synth_past_its_limit_reports_a_witness(capsys):
    """With --witness, a transfer line past --max-states is reported not empty, with one
    string the exact supervisor accepts; without it, the limit is an error (status 2)."""
    from supervisor import supcon

    files = [EXAMPLES / f"transfer_line_{name}.gen" for name in ("M1", "E1", "M2", "M3", "E2")]
    args = ["synth", str(files[0]), str(files[1]), "--plant", str(files[2]),
            "--plant", str(files[3]), "--spec", str(files[4]), "--max-states", "10"]
    assert main(args) == 2
    assert "max_states=10" in capsys.readouterr().err
    assert main([*args, "--witness", "--format", "json"]) == 0
    row = json.loads(capsys.readouterr().out)
    assert not row["empty"] and "max_states=10" in row["limit"]
    exact = supcon([read_gen(f) for f in (files[0], files[2], files[3])],
                   [read_gen(f) for f in (files[1], files[4])])
    # (the line starts marked, so the empty string is a witness)
    assert isinstance(row["witness"], list) and exact.accepts(row["witness"])
    assert main([*args, "--witness", "--minimize"]) == 2
    assert "--witness cannot be combined" in capsys.readouterr().err


def test_a_symbolic_limit_prints_one_line_and_nothing_at_exit(tmp_path):
    """Past the memory budget, the symbolic engine's error is the only line: the BDDs its
    frames held are freed before the manager (else dd prints "Still N nodes referenced
    upon shutdown" as the interpreter exits)."""
    import pytest

    pytest.importorskip("dd.cudd")
    from benchmarks.bench_reliability import _gen_files

    _gen_files(tmp_path)
    line = [x for i in range(1, 30) for x in ("--plant", f"m{i}.gen")]
    buffers = [x for i in range(1, 29) for x in ("--spec", f"b{i}.gen")]
    done = subprocess.run([sys.executable, "-m", "fibersct", "synth", "m0.gen", "b0.gen",
                           *line, *buffers, "--engine", "symbolic", "--max-memory", "16M"],
                          cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True)   # (one pipe for both: how dd's message showed)
    assert done.returncode == 2
    assert done.stdout.strip().splitlines() == [done.stdout.strip()]
    assert "memory budget 16 MiB" in done.stdout
