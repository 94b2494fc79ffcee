"""``fibersct plan``: one observation from a configuration and a target list, checked against
an independent polygon model of the MOONS avoidance zones."""

import csv
import json

import numpy as np
import shapely

from fibersct.cli import main
from fibersct.plan import plan_observation
from models.geometry import arm_segments, from_instrument
from models.instrument import read_configuration

CONFIG, TARGETS = "examples/moons_7.cfg", "examples/moons_7_targets.txt"


def test_plan_writes_rows_and_a_trajectory(tmp_path, capsys):
    assert main(["plan", CONFIG, TARGETS, "--out", str(tmp_path), "--format", "json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["id"] for r in rows] == [14, 15, 16, 27, 28, 29, 40]
    assert all(r["status"] == "reached" and r["fibre_error_um"] <= 20.0 for r in rows)
    with (tmp_path / "trajectory.csv").open() as handle:
        frames = list(csv.DictReader(handle))
    first = [f for f in frames if float(f["time_s"]) == 0.0]
    # instrument angles: every positioner starts at its default (0, 0) (orientation in alpha)
    assert {(f["id"], float(f["beta_deg"])) for f in first} == {(str(i), 0.0) for i in
                                                                (14, 15, 16, 27, 28, 29, 40)}
    assert (tmp_path / "plan.csv").read_text().startswith("id,r_mm,theta_deg")


def _zone_shapes(spec, centers, poses):
    """Every zone of every positioner as a shapely geometry grown by its radius and the
    safety margin (built from the arm segments with shapely's own affine maps)."""
    segments = arm_segments(spec, centers, poses[:, 0], poses[:, 1])
    shapes = {}
    for zone in spec.envelope.zones:
        local = zone.vertices
        base = (shapely.Polygon(local) if len(local) >= 3 else shapely.Point(local[0]))
        placed = []
        for p in range(centers.shape[0]):
            (ex, ey), (fx, fy) = segments[p, 1]
            angle = np.degrees(np.arctan2(fy - ey, fx - ex))
            moved = shapely.affinity.translate(shapely.affinity.rotate(base, angle,
                                                                        origin=(0, 0)), ex, ey)
            placed.append(moved.buffer(zone.radius_mm + spec.safety_mm, quad_segs=32))
        shapes[zone.name] = placed
    return shapes


def _collisions(spec, plane, poses) -> list:
    shapes = _zone_shapes(spec, plane.centers, poses)
    hits = []
    for i, j in plane.neighbours.tolist():
        for a, b in spec.envelope.meets:
            for x, y in ((a, b), (b, a)):
                if shapes[x][i].intersects(shapes[y][j]):
                    hits.append((i, j, x, y))
    return hits


def test_the_plan_is_collision_free_between_frames_by_polygons():
    plan = plan_observation(CONFIG, TARGETS)
    plane = plan.configuration.focal_plane
    spec = plane.spec
    frames = plan.result.trajectory
    assert frames is not None and frames.shape[0] > 100
    # frames and the midpoints between them (the polygons are 0.0012 mm inside the true
    # discs at 32 segments a quarter: a hit would be a real overlap)
    picked = list(range(0, frames.shape[0], 7)) + [frames.shape[0] - 1]
    for k in picked:
        assert not _collisions(spec, plane, frames[k]), f"frame {k}"
        if k + 1 < frames.shape[0]:
            middle = (frames[k] + frames[k + 1]) / 2
            assert not _collisions(spec, plane, middle), f"between frames {k} and {k + 1}"
    # and the poses in instrument angles map back to the kinematic ones
    assert np.allclose(from_instrument(spec, [0.0, 0.0]), plane.home_poses[0])


def test_plan_refuses_a_target_for_a_locked_positioner(tmp_path, capsys):
    config = tmp_path / "locked.cfg"
    config.write_text(open(CONFIG).read().replace('INS.POS15.LOCK "F"', 'INS.POS15.LOCK "T"'))
    assert read_configuration(config).locked.tolist() == [False, True] + [False] * 5
    assert main(["plan", str(config), TARGETS, "--out", str(tmp_path / "out")]) == 2
    assert "positioner 15 is locked" in capsys.readouterr().err


def test_plan_names_the_bad_line(tmp_path, capsys):
    targets = tmp_path / "bad.txt"
    targets.write_text("14 21.1 99.5 R 1\n15 48.5 336.0 X 2\n")
    assert main(["plan", CONFIG, str(targets), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "bad.txt:2: parity 'X' is not R or L" in err and "Traceback" not in err


def test_hybrid_study_on_a_configuration_layout(tmp_path, capsys):
    out = tmp_path / "study"
    code = main(["hybrid", "--spec", "MOONS", "--layout", CONFIG, "--scenarios", "1",
                 "--assigners", "oas", "--direction", "reverse", "--final-collisions",
                 "resolve", "--t-max", "60", "--jobs", "1", "--out", str(out),
                 "--format", "json"])
    assert code == 0
    record = json.loads((out / "results.jsonl").read_text().splitlines()[0])
    assert record["population"] == 7
    assert record["max_fibre_error_um"] is None or record["max_fibre_error_um"] <= 20.0


def test_colliding_final_poses_are_planned_around_not_raised(tmp_path):
    from assignment.metrics import final_pose_collisions
    from assignment.scenarios import fibre_separated
    from models.instrument import TargetList, write_target_list

    plane = read_configuration(CONFIG).focal_plane
    field, a = fibre_separated(plane, 4.0, seed=0)
    hits = final_pose_collisions(plane, a)
    assert len(hits) == 1                      # one pair of final poses collides
    targets = write_target_list(tmp_path / "colliding.txt", plane,
                                TargetList(field, np.arange(7), a.parity.astype(int)))
    rows = plan_observation(CONFIG, targets).rows()
    blocked = [r for r in rows if r["status"] == "blocked"]
    assert len(blocked) == 1 and blocked[0]["id"] in plane.ids[hits[0]].tolist()
    assert blocked[0]["blocked_by"]            # names the neighbour that keeps it home
    resolved = plan_observation(CONFIG, targets, final_collisions="resolve").rows()
    assert all(r["status"] == "reached" for r in resolved)   # a parity flip clears it


def test_a_study_on_a_targets_file(tmp_path, capsys):
    out = tmp_path / "study"
    code = main(["states", "--spec", "MOONS", "--layout", CONFIG, "--targets", TARGETS,
                 "--assigners", "optimal", "--final-collisions", "resolve", "--resolution",
                 "60", "--jobs", "1", "--out", str(out), "--format", "json"])
    assert code == 0
    records = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert len(records) == 1 and records[0]["assigned"] == 7      # the file's seven targets
    assert main(["hybrid", "--targets", TARGETS, "--scenarios", "3", "--out",
                 str(tmp_path / "other")]) == 2
    assert "fixes the field; give --scenarios 1" in capsys.readouterr().err
