"""Figures of schedules (fibersct.plots)."""

import numpy as np

from assignment.scenarios import fully_assigned
from fibersct.plots import plot_schedule, schedule_poses
from models import hex_focal_plane
from models.coordination import coordination_supervisor


def test_schedule_frames_go_from_home_to_the_targets_and_the_png_is_written(tmp_path):
    plane = hex_focal_plane(3)
    field, assignment = fully_assigned(plane, seed=1)
    result = coordination_supervisor(plane, assignment, resolution_deg=30)
    schedule = result.schedule()
    frames, moving = schedule_poses(plane, schedule)
    assert len(frames) == len(schedule) + 1
    assert np.allclose(frames[0], plane.home_poses)
    assert np.allclose(frames[-1], assignment.poses) and moving[-1] == set()
    assert any(moving)                    # positioners are drawn mid-move at some instant
    path = plot_schedule(plane, schedule, tmp_path / "schedule.png", targets=field.xy)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
