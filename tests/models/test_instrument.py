"""Instrument files: configuration, target lists and wok layouts read, written, refused."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from models import MOONS, SDSS_V, FocalPlane, Targets
from models.instrument import (
    TargetList,
    polar_to_xy,
    read_configuration,
    read_layout,
    read_target_list,
    read_wok_layout,
    write_configuration,
    write_target_list,
    write_wok_layout,
    xy_to_polar,
)

EXAMPLE = "examples/moons_7.cfg"
FIXTURE_OK = [HealthCheck.function_scoped_fixture]  # tmp_path is shared, files overwritten
TOLERANCE_MM = 1e-8   # 12 significant digits of r and theta: nanometres at r < 1 m


def test_polar_convention_is_clockwise_from_y():
    assert polar_to_xy(10.0, 90.0) == pytest.approx([10.0, 0.0])
    assert polar_to_xy(10.0, 0.0) == pytest.approx([0.0, 10.0])
    r, theta = xy_to_polar([[-3.0, 0.0]])
    assert (float(r[0]), float(theta[0])) == pytest.approx((3.0, 270.0))


def test_the_example_configuration():
    config = read_configuration(EXAMPLE)
    plane, spec = config.focal_plane, config.spec
    assert plane.ids.tolist() == [14, 15, 16, 27, 28, 29, 40]
    assert plane.centers[plane.index_of(27)] == pytest.approx([MOONS.pitch_mm, 0.0])
    assert spec.beta_limits_deg == (0.0, 330.0) and spec.tolerance_mm == 0.02
    assert spec.alpha_rpm == 2.78 and spec.envelope is not None
    assert plane.home_poses[plane.index_of(16)].tolist() == [30.0, 180.0]
    assert not config.locked.any()
    field = read_target_list("examples/moons_7_targets.txt", plane)
    by_centre = read_target_list("examples/moons_7_targets_by_centre.txt", plane)
    assert np.abs(field.targets.xy - by_centre.targets.xy).max() < 1e-3   # 4 decimals
    assert by_centre.positioner.tolist() == field.positioner.tolist()
    assert field.targets.priority.tolist() == [1, 2, 3, 4, 1, 2, 3]
    assert read_layout(EXAMPLE).n_positioners == 7
    wok = read_layout("examples/sdss_wok_37.csv")
    assert wok.spec is SDSS_V and wok.ids[:2].tolist() == [100, 101]


@st.composite
def planes(draw):
    n = draw(st.integers(1, 12))
    centres = draw(st.lists(st.tuples(st.floats(-400, 400), st.floats(-400, 400)),
                            min_size=n, max_size=n))
    offsets = draw(st.lists(st.floats(-180, 180), min_size=n, max_size=n))
    ids = draw(st.lists(st.integers(0, 10**6), min_size=n, max_size=n, unique=True))
    limits = None
    if draw(st.booleans()):
        limits = [[[draw(st.floats(-180, -10)), draw(st.floats(10, 180))],
                   [draw(st.floats(0, 170)), draw(st.floats(190, 330))]] for _ in range(n)]
    return FocalPlane(centres, MOONS, alpha_offsets_deg=offsets, limits_deg=limits, ids=ids)


@settings(max_examples=60, deadline=None, suppress_health_check=FIXTURE_OK)
@given(plane=planes(), locked=st.booleans())
def test_configuration_round_trip(tmp_path, plane, locked):
    path = write_configuration(tmp_path / "plane.cfg", plane,
                               locked=np.full(plane.n_positioners, locked))
    config = read_configuration(path)
    back = config.focal_plane
    assert back.ids.tolist() == plane.ids.tolist()
    assert np.abs(back.centers - plane.centers).max() < TOLERANCE_MM
    assert np.abs(back.joint_limits - plane.joint_limits).max() < 1e-9
    assert np.abs(back.home_poses - plane.home_poses).max() < 1e-9
    assert config.locked.tolist() == [locked] * plane.n_positioners
    for name in ("l1_mm", "l2_mm", "w1_mm", "w2_mm", "alpha_rpm", "beta_rpm", "safety_mm",
                 "beta_limits_deg", "alpha_limits_deg", "tolerance_mm", "envelope"):
        assert getattr(config.spec, name) == pytest.approx(getattr(MOONS, name)) \
            if name != "envelope" else config.spec.envelope == MOONS.envelope


@settings(max_examples=40, deadline=None, suppress_health_check=FIXTURE_OK)
@given(plane=planes(), data=st.data())
def test_target_list_round_trip(tmp_path, plane, data):
    n = plane.n_positioners
    chosen = data.draw(st.lists(st.integers(0, n - 1), unique=True, max_size=n))
    xy = data.draw(st.lists(st.tuples(st.floats(-400, 400), st.floats(-400, 400)),
                            min_size=len(chosen), max_size=len(chosen)))
    parity = data.draw(st.lists(st.sampled_from([1, -1]), min_size=len(chosen),
                                max_size=len(chosen)))
    priority = data.draw(st.lists(st.integers(0, 9), min_size=len(chosen),
                                  max_size=len(chosen)))
    field = TargetList(Targets(np.array(xy).reshape(-1, 2), np.array(priority, np.int64)),
                       np.array(chosen, np.int64), np.array(parity, np.int64))
    for by in ("id", "centre"):
        distinct = np.unique(np.round(plane.centers, 6), axis=0).shape[0] == n
        if by == "centre" and not distinct:
            continue
        back = read_target_list(write_target_list(tmp_path / f"{by}.txt", plane, field, by),
                                plane)
        assert back.positioner.tolist() == chosen
        assert back.parity.tolist() == parity
        assert back.targets.priority.tolist() == priority
        assert np.abs(back.targets.xy - field.targets.xy).max(initial=0) < TOLERANCE_MM


def test_the_flag_variant_reads_left_then_right(tmp_path):
    plane = read_configuration(EXAMPLE).focal_plane
    path = tmp_path / "flags.txt"
    path.write_text("0 0 21.1819 99.5548 0 1 1\n25.2587 330 48.5184 336.0675 1 0 2\n")
    field = read_target_list(path, plane)
    assert field.parity.tolist() == [1, -1]
    assert field.positioner.tolist() == [0, 1]


def test_wok_layout_round_trip(tmp_path):
    plane = FocalPlane([[0, 0], [22.4, 0], [11.2, 19.4]], SDSS_V, ids=[5, 9, 2])
    back = read_wok_layout(write_wok_layout(tmp_path / "wok.csv", plane))
    assert back.ids.tolist() == [5, 9, 2]
    assert np.abs(back.centers - plane.centers).max() < TOLERANCE_MM


GOOD = """INS.POS.LENGTH1 8.0;
INS.POS14.RFOCAL 43.7;
INS.POS14.THFOCAL 180.0;
"""


@pytest.mark.parametrize("text, message", [
    ("INS.POS.LENGTH1 eight;\n", r"cfg:1: INS.POS.LENGTH1: 'eight' is not a number"),
    (GOOD + "INS.POS.LENGTH1 8.0;\n", r"cfg:4: INS.POS.LENGTH1 is given again \(first on line 1\)"),
    (GOOD + "INS.POS.COLOUR 3;\n", r"cfg:4: unknown shared parameter INS.POS.COLOUR"),
    (GOOD + "INS.POS14.HUE 3;\n", r"cfg:4: unknown positioner parameter INS.POS14.HUE"),
    ("INS.POS3.RFOCAL 25.0;\n", r"cfg:1: positioner 3 has no INS.POS3.THFOCAL"),
    (GOOD + 'INS.POS14.LOCK "maybe";\n', r"cfg:4: INS.POS14.LOCK: 'maybe' is not T or F"),
    (GOOD + "INS.POS15.RFOCAL inf;\n", r"cfg:4: INS.POS15.RFOCAL: 'inf' is not finite"),
    ("INS.POS.LENGTH1 8.0;\n", r"cfg: no positioner"),
    (GOOD + "INS.POS.FAST1 0;\n", r"cfg: PositionerSpec.alpha_rpm must be positive"),
    (GOOD + "INS.POS.WIDTH1;\n", r"cfg:4: 'INS.POS.WIDTH1' has no value"),
])
def test_bad_configuration_lines_are_named(tmp_path, text, message):
    path = tmp_path / "bad.cfg"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        read_configuration(path)


def test_non_utf8_configuration_names_the_line(tmp_path):
    path = tmp_path / "bad.cfg"
    path.write_bytes(GOOD.encode() + b"# caf\xe9\n")
    with pytest.raises(ValueError, match=r"bad.cfg:4: not UTF-8"):
        read_configuration(path)


@pytest.mark.parametrize("line, message", [
    ("14 21.0 99.0 R", r"txt:2: expected 5 columns"),
    ("25.2587 330 21.0 99.0 1 1 1", r"txt:2: parity flags '1 1' must be '1 0' \(left\)"),
    ("99 21.0 99.0 R 1", r"txt:2: no positioner has id 99"),
    ("x 21.0 99.0 R 1", r"txt:2: positioner id 'x' is not a whole number"),
    ("15 21.0 99.0 Q 1", r"txt:2: parity 'Q' is not R or L"),
    ("15 21.0 99.0 R 1.5", r"txt:2: priority '1.5' is not a whole number"),
    ("15 21.0 north R 1", r"txt:2: theta 'north' is not a number"),
    ("14 21.0 99.0 L 1", r"txt:2: positioner 14 already has a target \(line 1\)"),
    ("25.0 30.0 21.0 99.0 R 1", r"txt:2: no positioner is centred at r = 25.0, theta = 30.0"),
])
def test_bad_target_lines_are_named(tmp_path, line, message):
    plane = read_configuration(EXAMPLE).focal_plane
    path = tmp_path / "bad.txt"
    path.write_text("14 21.0 99.0 R 1\n" + line + "\n")
    with pytest.raises(ValueError, match=message):
        read_target_list(path, plane)


def test_bad_wok_layouts_are_named(tmp_path):
    path = tmp_path / "wok.csv"
    path.write_text("positioner_id,x_wok,y_wok\n1,0,0\n2,abc,3\n")
    with pytest.raises(ValueError, match=r"wok.csv:3: bad coordinates"):
        read_wok_layout(path)
    path.write_text("id,u,v\n1,0,0\n")
    with pytest.raises(ValueError, match=r"wok.csv: missing columns"):
        read_wok_layout(path)
    path.write_text("positioner_id,x_wok,y_wok\n1,0,0\n1,30,0\n")
    with pytest.raises(ValueError, match=r"wok.csv: positioner id 1 is given twice"):
        read_wok_layout(path)
