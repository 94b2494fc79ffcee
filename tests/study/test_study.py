"""The study's pieces: tasks, the results directory, the summary and its formats."""

import csv
import io
import json
import math
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from assignment import assign, resolve_final_collisions
from fibersct.metrics import METRICS, summarize
from fibersct.report import format_summary, write_summary
from fibersct.results import ResultsDirectory, StudyError
from fibersct.runner import run_tasks
from fibersct.scenarios import (
    TIMING_FIELDS,
    HybridStudy,
    StatesStudy,
    Task,
    scenario_field,
    task_seed,
)
from models.coordination import coordination_supervisor
from models.targets import clustered_targets


def _without_timing(record):
    return {k: v for k, v in record.items() if k not in TIMING_FIELDS}


def test_a_task_is_a_function_of_its_key():
    study = StatesStudy(populations=(3,), scenarios=2, assigners=("oas", "random"), seed=4)
    task = Task(3, 1, "random")
    assert _without_timing(study.run(task)) == _without_timing(study.run(task))
    # every assigner sees the same field; another scenario or seed gives another one
    _, field = scenario_field(study, 3, 1)
    assert np.array_equal(field.xy, scenario_field(study, 3, 1)[1].xy)
    assert not np.array_equal(field.xy, scenario_field(study, 3, 0)[1].xy)
    other = StatesStudy(populations=(3,), scenarios=2, seed=5)
    assert not np.array_equal(field.xy, scenario_field(other, 3, 1)[1].xy)


def test_states_record_matches_the_coordination_supervisor_it_reports():
    study = StatesStudy(populations=(2,), scenarios=3, assigners=("oas",), seed=0)
    for scenario in range(3):
        record = study.run(Task(2, scenario, "oas"))
        plane, field = scenario_field(study, 2, scenario)
        a = assign(plane, field, "oas", seed=task_seed(0, 2, scenario, 1))
        result = coordination_supervisor(plane, a, resolution_deg=study.resolution_deg)
        assert (record["status"], record["states"], record["transitions"]) == (
            result.status, result.states, result.transitions)
        assert record["assigned"] == record["coordinated"] == a.n_assigned


@pytest.mark.parametrize("assigner", ["oas", "optimal"])
def test_a_resolved_states_record_synthesizes_the_clear_assignment(assigner):
    study = StatesStudy(populations=(7,), scenarios=1, assigners=(assigner,),
                        final_collisions="resolve")
    record = study.run(Task(7, 0, assigner))
    plane, field = scenario_field(study, 7, 0)
    a = assign(plane, field, assigner, seed=task_seed(0, 7, 0, 1))
    clear = resolve_final_collisions(plane, field, a)
    result = coordination_supervisor(plane, clear, resolution_deg=study.resolution_deg)
    assert (record["status"], record["states"]) == (result.status, result.states)
    assert record["assigned"] == a.n_assigned and record["coordinated"] == clear.n_assigned
    assert "target pose" not in result.reason
    if assigner == "optimal":                     # already clear: nothing to drop
        assert record["coordinated"] == record["assigned"]


def test_a_clustered_field_is_drawn_for_every_assigner_alike():
    study = HybridStudy(populations=(19,), scenarios=1, field="clustered",
                        targets_per_positioner=2.0)
    plane, field = scenario_field(study, 19, 0)
    again = clustered_targets(plane, 38, seed=task_seed(0, 19, 0, 0))
    assert np.array_equal(field.xy, again.xy) and len(field) == 38


def test_hybrid_record_is_consistent():
    study = HybridStudy(populations=(7,), scenarios=1, assigners=("oas",), t_max_s=2.0)
    record = study.run(Task(7, 0, "oas"))
    assert 0 <= record["converged"] <= record["assigned"] <= 7
    assert record["convergence_rate"] == pytest.approx(
        record["converged"] / record["assigned"] if record["assigned"] else 1.0)
    assert record["collisions"] == 0 and record["simulated_s"] <= 2.0 + 1e-9


def test_resolved_reverse_hybrid_record_is_consistent():
    study = HybridStudy(populations=(19,), scenarios=1, assigners=("oas",), t_max_s=6.0,
                        direction="reverse", final_collisions="resolve")
    record = study.run(Task(19, 0, "oas"))
    plane, targets = scenario_field(study, 19, 0)
    assigned = assign(plane, targets, "oas", seed=task_seed(study.seed, 19, 0, 1))
    resolved = resolve_final_collisions(plane, targets, assigned)
    assert record["assigned"] == assigned.n_assigned
    assert record["coordinated"] == record["clear_finals"] == resolved.n_assigned
    assert record["converged"] + record["given_up"] == record["coordinated"]
    assert record["convergence_of_assigned"] == pytest.approx(
        record["converged"] / record["assigned"])
    assert record["convergence_rate"] == pytest.approx(
        record["converged"] / record["coordinated"])
    assert record["collisions"] == 0


def test_pool_and_serial_runs_give_the_same_records():
    study = StatesStudy(populations=(2, 3), scenarios=2, assigners=("oas", "drainage"))
    serial, pooled = [], []
    run_tasks(study, study.tasks(), serial.append, jobs=1)
    run_tasks(study, study.tasks(), pooled.append, jobs=2)
    key = lambda r: (r["population"], r["scenario"], r["assigner"])  # noqa: E731
    assert [_without_timing(r) for r in sorted(serial, key=key)] == \
        [_without_timing(r) for r in sorted(pooled, key=key)]
    assert len(serial) == len(study.tasks()) == 8


@pytest.mark.parametrize("options, message", [
    (dict(populations=(0,)), "populations"),
    (dict(scenarios=0), "scenarios"),
    (dict(assigners=("nosuch",)), "nosuch"),
    (dict(resolution_deg=0), "resolution"),
    (dict(model="line"), "model"),
    (dict(engine="bdd"), "engine"),
])
def test_bad_study_configuration_is_named(options, message):
    with pytest.raises(ValueError, match=message):
        StatesStudy(**options)


@pytest.mark.parametrize("options, message", [
    (dict(direction="sideways"), "sideways"), (dict(final_collisions="ignore"), "ignore"),
    (dict(t_max_s=0.0), "t_max")])
def test_bad_hybrid_configuration_is_named(options, message):
    with pytest.raises(ValueError, match=message):
        HybridStudy(**options)


def test_results_directory_resumes_and_drops_a_cut_line(tmp_path):
    config = StatesStudy(populations=(2,), scenarios=2).as_dict()
    store = ResultsDirectory(tmp_path, config)
    store.append(dict(population=2, scenario=0, assigner="oas", states=3))
    store.append(dict(population=2, scenario=1, assigner="oas", states=5))
    with open(store.results_file, "a") as out:
        out.write('{"population": 2, "scenario": 0, "assig')   # killed mid-write
    store.close()
    again = ResultsDirectory(tmp_path, config, resume=True)
    assert again.done == {(2, 0, "oas"), (2, 1, "oas")}
    again.append(dict(population=2, scenario=0, assigner="random", states=7))
    lines = again.results_file.read_text().splitlines()
    assert [json.loads(line)["states"] for line in lines] == [3, 5, 7]


def test_results_directory_refuses_to_overwrite_or_resume_another_run(tmp_path):
    config = StatesStudy(populations=(2,), scenarios=2).as_dict()
    with ResultsDirectory(tmp_path, config) as store:
        store.append(dict(population=2, scenario=0, assigner="oas"))
    with pytest.raises(StudyError, match="--resume"):
        ResultsDirectory(tmp_path, config)
    other = StatesStudy(populations=(2,), scenarios=3).as_dict()
    with pytest.raises(StudyError, match="scenarios differ"):
        ResultsDirectory(tmp_path, other, resume=True)
    with ResultsDirectory(tmp_path, other, force=True) as forced:
        assert forced.done == set()
    fresh = ResultsDirectory(tmp_path / "new", config, resume=True)  # nothing there: start
    assert fresh.done == set() and fresh.config_file.exists()


def test_results_directory_names_a_corrupt_line(tmp_path):
    config = {"command": "states"}
    store = ResultsDirectory(tmp_path, config)
    store.append(dict(population=2, scenario=0, assigner="oas"))
    store.close()
    text = store.results_file.read_text()
    store.results_file.write_text("garbage\n" + text)
    with pytest.raises(StudyError, match=r"results.jsonl:1:"):
        ResultsDirectory(tmp_path, config, resume=True)
    store.results_file.write_bytes(text.encode() + b'{"population": 2, "assigner": "\xff"}\n'
                                   + text.encode())
    with pytest.raises(StudyError, match=r"results.jsonl:2: not UTF-8 text \(byte 0xff\)"):
        ResultsDirectory(tmp_path, config, resume=True)


def test_results_directory_has_one_writer(tmp_path):
    config = {"command": "states"}
    with ResultsDirectory(tmp_path, config):
        with pytest.raises(StudyError, match=rf"in use by another run \(process {os.getpid()}\)"):
            ResultsDirectory(tmp_path, config, resume=True)
    with ResultsDirectory(tmp_path, config, resume=True) as again:  # released: opens
        assert again.done == set()


records_strategy = st.lists(st.fixed_dictionaries({
    "population": st.sampled_from([2, 7]),
    "assigner": st.sampled_from(["oas", "random"]),
    "status": st.sampled_from(["ok", "empty", "over_limit"]),
    "states": st.integers(1, 10 ** 30), "transitions": st.integers(1, 10 ** 31),
    "largest_component": st.integers(1, 10 ** 6), "modular_states": st.integers(1, 10 ** 7),
    "synthesis_seconds": st.floats(0, 100),
}), min_size=1, max_size=30)


@settings(max_examples=60)
@given(records_strategy)
def test_summary_statistics_are_ordered_and_count_every_record(records):
    rows = summarize("states", records)
    assert sum(r["scenarios"] for r in rows) == len(records)
    for row in rows:
        mine = [r for r in records if (r["population"], r["assigner"]) ==
                (row["population"], row["assigner"])]
        assert (row["status_ok"] + row["status_empty"] + row["status_over_limit"]
                + row["status_nonempty"]) == len(mine)
        ok = [r["states"] for r in mine if r["status"] == "ok"]
        if not ok:
            assert row["states_median"] is None
            continue
        assert min(ok) * (1 - 1e-9) <= row["states_p10"] <= row["states_median"] * (1 + 1e-9)
        assert row["states_median"] <= row["states_p90"] * (1 + 1e-9) <= max(ok) * (1 + 1e-6)
        assert row["states_mean"] == pytest.approx(sum(ok) / len(ok), rel=1e-9)


def test_summary_keys_are_the_same_in_every_format(tmp_path):
    records = [dict(population=7, assigner=a, convergence_rate=c, deadlocks=d, collisions=0)
               for a, c, d in [("oas", 1.0, 0), ("oas", 0.5, 2), ("random", 0.25, 4)]]
    rows = summarize("hybrid", records)
    expected = ["population", "assigner", "scenarios"] + [
        f"{m}_{s}" for m in METRICS["hybrid"] for s in ("median", "mean", "p10", "p90")]
    assert [list(r) for r in rows] == [expected, expected]
    as_json = [json.loads(line) for line in format_summary("hybrid", rows, "json").splitlines()]
    as_csv = list(csv.DictReader(io.StringIO(format_summary("hybrid", rows, "csv"))))
    assert [list(r) for r in as_json] == [list(r) for r in as_csv] == [expected, expected]
    assert as_json[0]["convergence_rate_median"] == 0.75
    assert math.isclose(float(as_csv[1]["deadlocks_mean"]), 4.0)
    table = format_summary("hybrid", rows, "table")
    assert "75.0 %" in table and "random" in table
    csv_path, md_path = write_summary("hybrid", rows, tmp_path)
    assert csv_path.read_text() == format_summary("hybrid", rows, "csv")
    assert md_path.read_text().startswith("| population | assigner |")
