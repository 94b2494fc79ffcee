"""Instrument files: MOONS fibre-positioner configurations, target lists, SDSS-V wok layouts.

Three formats, each read and written (see docs/geometry.md and the examples under
``examples/``):

- **Configuration** (``.cfg``): key–value lines ``KEY VALUE;  # comment`` in the style of ESO
  parameter files. ``INS.POS.<NAME>`` keys hold the parameters shared by every positioner
  (arm lengths and widths, joint limits and defaults, speeds, tolerance, avoidance zones);
  ``INS.POS<id>.<NAME>`` keys one positioner's centre in focal-plane polar coordinates
  (``RFOCAL`` in mm, ``THFOCAL`` in degrees clockwise from the y axis, so ``x = r sin θ`` and
  ``y = r cos θ``), its orientation as assembled (``ORIENT``), a lock flag and, where given, its
  own joint limits. Joint angles are the instrument's: beta from its datum.
- **Target list** (``.txt``): one target per line, whitespace separated: ``id r θ parity
  priority``, or ``r_centre θ_centre r θ parity priority`` naming the positioner by its centre;
  parity ``R`` (right armed, +1) or ``L`` (left armed, −1). The MOONS test cases' variant
  ``r_centre θ_centre r θ left right priority`` gives the parity as two 0/1 flags.
- **Wok layout** (``.csv``): robot centres, columns ``x_wok, y_wok`` (or ``xWok, yWok``,
  ``x_mm, y_mm``, ``x, y``) and optionally ``positioner_id`` (or ``robotID``).

Every malformed line is refused with ``ValueError`` naming the file and line.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from models.envelope import moons_zones
from models.focal_plane import FocalPlane
from models.geometry import MOONS, SDSS_V, PositionerSpec
from models.targets import Targets

__all__ = ["CENTRE_MATCH_MM", "Configuration", "TargetList", "read_configuration",
           "read_field", "read_layout", "read_target_list", "read_wok_layout",
           "write_configuration", "write_target_list", "write_wok_layout"]

CENTRE_MATCH_MM = 0.01
"""A target list that names positioners by their centres matches a centre within this."""

_PARITIES = {"R": 1, "+1": 1, "1": 1, "L": -1, "-1": -1}
_PARITY_LETTER = {1: "R", -1: "L"}
_KEY = re.compile(r"^INS\.POS(\d*)\.([A-Z0-9_]+)$")

_SHARED_NUMBERS = ("LENGTH1", "LENGTH2", "WIDTH1", "WIDTH2", "LOW1", "HIGH1", "DEF1", "LOW2",
                   "HIGH2", "DEF2", "SLOW1", "FAST1", "CHANGE1", "SLOW2", "FAST2", "CHANGE2",
                   "MAXSTEP", "MINDIST", "TOLER", "CURVRAD", "FPDIAM", "PSCALE", "B1", "B2",
                   "B3", "B4", "TB2", "W3", "W4", "D1", "D2", "DW", "SAFETY")
_POSITIONER_NUMBERS = ("RFOCAL", "THFOCAL", "ORIENT", "COLUMN", "ROW", "LOW1", "HIGH1", "LOW2",
                       "HIGH2")
_POSITIONER_FLAGS = ("SIM", "LOCK")
_ZONE_KEYS = dict(B1="metrology_length_mm", B2="metrology_overhang_mm", B3="snag_length_mm",
                  B4="safe_length_mm", TB2="metrology_triangle_mm", W3="snag_width_mm",
                  W4="metrology_width_mm", D1="datum_length_mm", D2="datum_rear_mm",
                  DW="datum_width_mm", MINDIST="fibre_diameter_mm")


def polar_to_xy(r, theta_deg) -> np.ndarray:
    """Focal-plane polar coordinates (θ clockwise from the y axis) as ``(..., 2)`` x, y."""
    theta = np.radians(np.asarray(theta_deg, dtype=float))
    r = np.asarray(r, dtype=float)
    return np.stack([r * np.sin(theta), r * np.cos(theta)], axis=-1)


def xy_to_polar(xy) -> tuple[np.ndarray, np.ndarray]:
    """``(r, θ)`` of focal-plane points, θ in [0, 360) degrees clockwise from the y axis."""
    xy = np.asarray(xy, dtype=float)
    return np.hypot(xy[..., 0], xy[..., 1]), np.mod(np.degrees(np.arctan2(xy[..., 0],
                                                                          xy[..., 1])), 360.0)


@dataclass(frozen=True, eq=False)
class Configuration:
    """A configuration file read: the shared spec, the focal plane (centres, orientations,
    per-positioner limits, ids) and which positioners are locked."""

    spec: PositionerSpec
    focal_plane: FocalPlane
    locked: np.ndarray
    ignored: tuple[str, ...] = field(default=())   # keys read but not modelled


@dataclass
class _Entry:
    value: str
    line: int


def _read_pairs(path: Path) -> dict[str, _Entry]:
    """The ``KEY VALUE`` pairs of a parameter file, by key, with their line numbers."""
    pairs: dict[str, _Entry] = {}
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as error:
        line = path.read_bytes()[:error.start].count(b"\n") + 1
        raise ValueError(f"{path}:{line}: not UTF-8 text") from None
    for number, raw in enumerate(text.splitlines(), start=1):
        body = raw.split("#", 1)[0].strip()
        if not body:
            continue
        body = body[:-1].rstrip() if body.endswith(";") else body
        key, _, value = body.partition(" ")
        key, value = key.strip(), value.strip().strip('"').strip()
        if key.startswith("PAF."):
            continue
        if not value:
            raise ValueError(f"{path}:{number}: {key!r} has no value")
        if key in pairs:
            raise ValueError(f"{path}:{number}: {key} is given again (first on line "
                             f"{pairs[key].line})")
        pairs[key] = _Entry(value, number)
    return pairs


def _number(path: Path, key: str, entry: _Entry) -> float:
    return _word_number(path, entry.line, entry.value, f"{key}:")


def _flag(path: Path, key: str, entry: _Entry) -> bool:
    if entry.value.upper() not in ("T", "F"):
        raise ValueError(f"{path}:{entry.line}: {key}: {entry.value!r} is not T or F")
    return entry.value.upper() == "T"


def _shared_spec(path: Path, shared: dict[str, float], base: PositionerSpec) -> PositionerSpec:
    """The base spec with the configuration's shared parameters (instrument angles turned
    into kinematic ones with the base's beta datum)."""
    datum = base.beta_datum_deg
    changes: dict = {}
    for key, name in (("LENGTH1", "l1_mm"), ("LENGTH2", "l2_mm"), ("WIDTH1", "w1_mm"),
                      ("WIDTH2", "w2_mm"), ("FAST1", "alpha_rpm"), ("FAST2", "beta_rpm"),
                      ("SAFETY", "safety_mm")):
        if key in shared:
            changes[name] = shared[key]
    if "LOW1" in shared or "HIGH1" in shared:
        changes["alpha_limits_deg"] = (shared.get("LOW1", base.alpha_limits_deg[0]),
                                       shared.get("HIGH1", base.alpha_limits_deg[1]))
    if "LOW2" in shared or "HIGH2" in shared:
        low, high = base.beta_limits_deg
        changes["beta_limits_deg"] = (shared.get("LOW2", low - datum) + datum,
                                      shared.get("HIGH2", high - datum) + datum)
    if "TOLER" in shared:
        changes["tolerance_mm"] = shared["TOLER"] / 1000.0      # microns in the file
    if "DEF1" in shared or "DEF2" in shared:
        changes["home_deg"] = (shared.get("DEF1", 0.0), shared.get("DEF2", 0.0) + datum)
    zones: dict = {name: shared[key] for key, name in _ZONE_KEYS.items() if key in shared}
    if zones or base.envelope is not None:
        changes["envelope"] = moons_zones(changes.get("l2_mm", base.l2_mm),
                                          beta_width_mm=changes.get("w2_mm", base.w2_mm),
                                          **zones)
    try:
        return replace(base, name=f"{base.name or 'custom'} ({path.name})", **changes)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None


def read_configuration(path: str | Path, base: PositionerSpec = MOONS) -> Configuration:
    """Read a fibre-positioner configuration file.

    ``base`` supplies what the file does not say (default :data:`~models.geometry.MOONS`,
    whose beta datum is the folded arm). Keys other than ``INS.POS…`` (acquisition cameras,
    fibres) and shared keys that are not modelled (speed floors, waveform steps, focal-plane
    curvature) are listed in ``ignored``.

    Examples
    --------
    >>> config = read_configuration("examples/moons_7.cfg")
    >>> config.focal_plane.n_positioners, config.spec.tolerance_mm
    (7, 0.02)
    """
    path = Path(path)
    pairs = _read_pairs(path)
    shared: dict[str, float] = {}
    own: dict[int, dict[str, float]] = {}
    first_line: dict[int, int] = {}
    locked: dict[int, bool] = {}
    ignored = []
    for key, entry in pairs.items():
        match = _KEY.match(key)
        if not match:
            ignored.append(key)
            continue
        number, name = match.groups()
        if not number:
            if name not in _SHARED_NUMBERS:
                raise ValueError(f"{path}:{entry.line}: unknown shared parameter {key}")
            shared[name] = _number(path, key, entry)
            continue
        ident = int(number)
        first_line.setdefault(ident, entry.line)
        if name in _POSITIONER_FLAGS:
            flag = _flag(path, key, entry)
            if name == "LOCK":
                locked[ident] = flag
        elif name in _POSITIONER_NUMBERS:
            own.setdefault(ident, {})[name] = _number(path, key, entry)
        else:
            raise ValueError(f"{path}:{entry.line}: unknown positioner parameter {key}")
    ignored += [f"INS.POS.{k}" for k in ("SLOW1", "CHANGE1", "SLOW2", "CHANGE2", "MAXSTEP",
                                         "CURVRAD", "FPDIAM", "PSCALE") if k in shared]
    spec = _shared_spec(path, shared, base)
    return _configuration(path, spec, own, first_line, locked, tuple(ignored))


def _configuration(path, spec, own, first_line, locked, ignored) -> Configuration:
    ids = list(first_line)           # in the order of the file
    if not ids:
        raise ValueError(f"{path}: no positioner (no INS.POS<id>.RFOCAL lines)")
    for ident in ids:
        missing = [k for k in ("RFOCAL", "THFOCAL") if k not in own.get(ident, {})]
        if missing:
            raise ValueError(f"{path}:{first_line[ident]}: positioner {ident} has no "
                             f"INS.POS{ident}.{missing[0]}")
    centres = polar_to_xy([own[i]["RFOCAL"] for i in ids], [own[i]["THFOCAL"] for i in ids])
    offsets = [own[i].get("ORIENT", 0.0) for i in ids]
    datum = spec.beta_datum_deg
    limits = [[[own[i].get("LOW1", spec.alpha_limits_deg[0]),
                own[i].get("HIGH1", spec.alpha_limits_deg[1])],
               [own[i].get("LOW2", spec.beta_limits_deg[0] - datum) + datum,
                own[i].get("HIGH2", spec.beta_limits_deg[1] - datum) + datum]] for i in ids]
    try:
        plane = FocalPlane(centres, spec, alpha_offsets_deg=offsets, limits_deg=limits,
                           ids=ids)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None
    return Configuration(spec, plane, np.array([locked.get(i, False) for i in ids]), ignored)


def _format(value: float) -> str:
    """12 significant digits: exact to far below a micrometre, and readable."""
    return f"{float(value):.12g}"


_DESCRIPTIONS = dict(
    LENGTH1="length of the alpha arms (mm)", LENGTH2="length of the beta arms (mm)",
    WIDTH1="width of the alpha arms (mm)", WIDTH2="width of the beta arms (mm)",
    LOW1="lower limit of alpha (deg)", HIGH1="upper limit of alpha (deg)",
    LOW2="lower limit of beta from its datum (deg)",
    HIGH2="upper limit of beta from its datum (deg)", DEF1="default (home) alpha (deg)",
    DEF2="default (home) beta (deg)", FAST1="top speed of alpha (rpm)",
    FAST2="top speed of beta (rpm)", TOLER="fibre positioning tolerance (microns)",
    SAFETY="safety margin around every avoidance zone (mm)",
    MINDIST="diameter of the fibre holder zone (mm)", B1="metrology rectangle length (mm)",
    B2="metrology overhang (mm)", B3="fibre snag triangle length (mm)",
    B4="safe part of the beta arm (mm)", TB2="metrology triangle length (mm)",
    W3="fibre snag triangle width (mm)", W4="metrology rectangle width (mm)",
    D1="datum actuator length (mm)", D2="datum actuator rear length (mm)",
    DW="datum actuator width (mm)")


def write_configuration(path: str | Path, focal_plane: FocalPlane, locked=None) -> Path:
    """Write ``focal_plane`` (its spec's shared parameters, every positioner's centre,
    orientation and own limits where they differ from the spec's) as a configuration file
    that :func:`read_configuration` reads back to the same plane."""
    path = Path(path)
    spec = focal_plane.spec
    datum = spec.beta_datum_deg
    lines = ["# fibre positioner configuration written by fibersct", "#",
             "# Parameters shared by every positioner (instrument angles: beta from its datum)."]
    home = spec.home_deg
    shared = dict(LENGTH1=spec.l1_mm, LENGTH2=spec.l2_mm, WIDTH1=spec.w1_mm,
                  WIDTH2=spec.w2_mm, LOW1=spec.alpha_limits_deg[0],
                  HIGH1=spec.alpha_limits_deg[1], LOW2=spec.beta_limits_deg[0] - datum,
                  HIGH2=spec.beta_limits_deg[1] - datum, FAST1=spec.alpha_rpm,
                  FAST2=spec.beta_rpm, TOLER=spec.tolerance_mm * 1000.0,
                  SAFETY=spec.safety_mm)
    if home is not None:
        shared.update(DEF1=home[0], DEF2=home[1] - datum)
    if spec.envelope is not None:
        shared.update(_zone_parameters(spec))
    lines += [f"INS.POS.{key:<10} {_format(value) + ';':<12} # {_DESCRIPTIONS[key]}"
              for key, value in shared.items()]
    lines += ["", "# One block per positioner: centre (r mm, theta deg clockwise from y), "
                  "orientation (deg)."]
    locked = np.zeros(focal_plane.n_positioners, bool) if locked is None else \
        np.asarray(locked, bool)
    r, theta = xy_to_polar(focal_plane.centers)
    default = np.array([spec.alpha_limits_deg, spec.beta_limits_deg])
    for k, ident in enumerate(focal_plane.ids.tolist()):
        lines += [f"INS.POS{ident}.RFOCAL {_format(r[k])};",
                  f"INS.POS{ident}.THFOCAL {_format(theta[k])};",
                  f"INS.POS{ident}.ORIENT {_format(focal_plane.alpha_offsets_deg[k])};",
                  f'INS.POS{ident}.LOCK "{"T" if locked[k] else "F"}";']
        relative = focal_plane.joint_limits[k].copy()
        relative[0] -= focal_plane.alpha_offsets_deg[k]
        if not np.allclose(relative, default, rtol=0, atol=1e-12):
            lines += [f"INS.POS{ident}.LOW1 {_format(relative[0, 0])};",
                      f"INS.POS{ident}.HIGH1 {_format(relative[0, 1])};",
                      f"INS.POS{ident}.LOW2 {_format(relative[1, 0] - datum)};",
                      f"INS.POS{ident}.HIGH2 {_format(relative[1, 1] - datum)};"]
        lines.append("")
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def _zone_parameters(spec: PositionerSpec) -> dict[str, float]:
    """The configuration keys of a MOONS-style envelope, recovered from its zones."""
    envelope = spec.envelope
    assert envelope is not None
    zones = {z.name: np.asarray(z.vertices, float) for z in envelope.zones}
    radius = {z.name: z.radius_mm for z in envelope.zones}
    if not {"fibre", "metrology", "snag", "datum", "beta1"} <= zones.keys():
        raise ValueError(f"spec {spec.name!r}: its envelope is not MOONS-style; a "
                         f"configuration file cannot describe it")
    l2 = spec.l2_mm
    metrology, snag, datum = zones["metrology"], zones["snag"], zones["datum"]
    levels = sorted(k for k in zones if k.startswith("beta"))
    start = l2 - (l2 - metrology[0, 0])
    return dict(MINDIST=2 * radius["fibre"], B1=l2 - metrology[0, 0],
                B2=start - zones[levels[-1]][1, 0], B3=start - snag[0, 0],
                B4=zones[levels[0]][0, 0], TB2=metrology[0, 0] - metrology[4, 0],
                W3=snag[2, 1] - snag[1, 1], W4=metrology[2, 1] - metrology[1, 1],
                D1=datum[1, 0], D2=-datum[0, 0], DW=datum[2, 1] - datum[1, 1])


@dataclass(frozen=True, eq=False)
class TargetList:
    """Targets with the positioner (index into the focal plane) and parity each is for."""

    targets: Targets
    positioner: np.ndarray
    parity: np.ndarray

    @property
    def pairs(self) -> list[tuple[int, int]]:
        """``(positioner, target)`` pairs, as ``Assignment.from_pairs`` takes them."""
        return [(int(p), t) for t, p in enumerate(self.positioner.tolist())]


def read_target_list(path: str | Path, focal_plane: FocalPlane) -> TargetList:
    """Read a target list for ``focal_plane``: ``id r θ parity priority`` lines (the
    positioner by its id), or ``r_centre θ_centre r θ parity priority`` (by its centre, matched
    within :data:`CENTRE_MATCH_MM`), or ``r_centre θ_centre r θ left right priority`` (the
    parity as two 0/1 flags). ``#`` starts a comment.

    Examples
    --------
    >>> config = read_configuration("examples/moons_7.cfg")
    >>> field = read_target_list("examples/moons_7_targets.txt", config.focal_plane)
    >>> len(field.targets), field.parity.tolist()[:3]
    (7, [1, -1, 1])
    """
    path = Path(path)
    xy, positioner, parity, priority = [], [], [], []
    first: dict[int, int] = {}
    for number, raw in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        words = raw.split("#", 1)[0].split()
        if not words:
            continue
        if len(words) not in (5, 6, 7):
            raise ValueError(f"{path}:{number}: expected 5 columns (id r theta parity "
                             f"priority), 6 (r_centre theta_centre r theta parity priority) "
                             f"or 7 (… left right priority), got {len(words)}")
        if len(words) == 7:
            words = words[:4] + [_flag_parity(path, number, words[4:6]), words[6]]
        p = _positioner_of(path, number, words[:-4], focal_plane)
        if p in first:
            raise ValueError(f"{path}:{number}: positioner {int(focal_plane.ids[p])} already "
                             f"has a target (line {first[p]})")
        first[p] = number
        r, theta = (_word_number(path, number, w, name) for w, name in
                    zip(words[-4:-2], ("r", "theta")))
        sign = _PARITIES.get(words[-2].upper())
        if sign is None:
            raise ValueError(f"{path}:{number}: parity {words[-2]!r} is not R or L")
        rank = _word_number(path, number, words[-1], "priority")
        if rank != int(rank) or rank < 0:
            raise ValueError(f"{path}:{number}: priority {words[-1]!r} is not a whole "
                             f"number ≥ 0")
        xy.append(polar_to_xy(r, theta))
        positioner.append(p)
        parity.append(sign)
        priority.append(int(rank))
    return TargetList(Targets(np.array(xy).reshape(-1, 2), np.array(priority, np.int64)),
                      np.array(positioner, np.int64), np.array(parity, np.int64))


def _flag_parity(path: Path, line: int, flags: list[str]) -> str:
    """``L`` or ``R`` from the ``left right`` 0/1 flags of the MOONS test cases."""
    if sorted(flags) != ["0", "1"]:
        raise ValueError(f"{path}:{line}: parity flags {' '.join(flags)!r} must be '1 0' "
                         f"(left) or '0 1' (right)")
    return "L" if flags[0] == "1" else "R"


def _word_number(path: Path, line: int, word: str, name: str) -> float:
    """``word`` as a finite number, or ``ValueError`` naming the file, line and ``name``."""
    try:
        value = float(word)
    except ValueError:
        raise ValueError(f"{path}:{line}: {name} {word!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{path}:{line}: {name} {word!r} is not finite")
    return value


def _positioner_of(path: Path, line: int, words: list[str], focal_plane: FocalPlane) -> int:
    if len(words) == 1:
        try:
            return focal_plane.index_of(int(words[0]))
        except ValueError:
            raise ValueError(f"{path}:{line}: positioner id {words[0]!r} is not a whole "
                             f"number") from None
        except KeyError:
            raise ValueError(f"{path}:{line}: no positioner has id {words[0]}") from None
    r, theta = (_word_number(path, line, w, name) for w, name in
                zip(words, ("r_centre", "theta_centre")))
    centre = polar_to_xy(r, theta)
    gap = np.hypot(*(focal_plane.centers - centre).T)
    best = int(np.argmin(gap))
    if gap[best] > CENTRE_MATCH_MM:
        raise ValueError(f"{path}:{line}: no positioner is centred at r = {r}, theta = "
                         f"{theta} (nearest {gap[best]:.3f} mm away)")
    return best


def write_target_list(path: str | Path, focal_plane: FocalPlane, target_list: TargetList,
                      by: str = "id") -> Path:
    """Write a target list (positioners ``by="id"`` or ``by="centre"``) that
    :func:`read_target_list` reads back."""
    if by not in ("id", "centre"):
        raise ValueError(f"by must be 'id' or 'centre', got {by!r}")
    path = Path(path)
    r, theta = xy_to_polar(target_list.targets.xy)
    rc, thc = xy_to_polar(focal_plane.centers)
    lines = []
    for k, p in enumerate(target_list.positioner.tolist()):
        who = (str(int(focal_plane.ids[p])) if by == "id" else
               f"{_format(rc[p])} {_format(thc[p])}")
        lines.append(f"{who} {_format(r[k])} {_format(theta[k])} "
                     f"{_PARITY_LETTER[int(target_list.parity[k])]} "
                     f"{int(target_list.targets.priority[k])}")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


_WOK_COLUMNS = (("x_wok", "y_wok"), ("xWok", "yWok"), ("x_mm", "y_mm"), ("x", "y"))
_ID_COLUMNS = ("positioner_id", "robotID")


def read_wok_layout(path: str | Path, spec: PositionerSpec = SDSS_V) -> FocalPlane:
    """Robot centres from a CSV wok layout (see the module docstring for the columns)."""
    path = Path(path)
    with path.open(newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        header = [name.strip() for name in (reader.fieldnames or [])]
        reader.fieldnames = header
        columns = next(((x, y) for x, y in _WOK_COLUMNS if x in header and y in header), None)
        if columns is None:
            raise ValueError(f"{path}: missing columns: need x_wok and y_wok (or xWok, yWok; "
                             f"x_mm, y_mm; x, y), found {header}")
        id_column = next((c for c in _ID_COLUMNS if c in header), None)
        xy, ids = [], []
        for number, row in enumerate(reader, start=2):
            values = [row[c] for c in columns]
            try:
                point = [float(v) for v in values]
            except (TypeError, ValueError):
                raise ValueError(f"{path}:{number}: bad coordinates {values}") from None
            if not all(map(math.isfinite, point)):
                raise ValueError(f"{path}:{number}: non-finite coordinates {values}")
            xy.append(point)
            if id_column:
                try:
                    ids.append(int(row[id_column]))
                except (TypeError, ValueError):
                    raise ValueError(f"{path}:{number}: {id_column} {row[id_column]!r} is not "
                                     f"a whole number") from None
    if not xy:
        raise ValueError(f"{path}: no robot centres")
    try:
        return FocalPlane(np.array(xy), spec, ids=ids or None)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None


def write_wok_layout(path: str | Path, focal_plane: FocalPlane) -> Path:
    """Write the plane's centres and ids as a wok layout CSV."""
    path = Path(path)
    rows = ["positioner_id,x_wok,y_wok"] + [
        f"{ident},{_format(x)},{_format(y)}"
        for ident, (x, y) in zip(focal_plane.ids.tolist(), focal_plane.centers.tolist())]
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def read_field(path: str | Path, focal_plane: FocalPlane) -> Targets:
    """A target field from a CSV file (``x_mm, y_mm[, priority]``, by its ``.csv`` suffix) or
    an instrument target list (its positions and priorities; its positioners and parities
    are not used)."""
    if Path(path).suffix.lower() == ".csv":
        return Targets.from_csv(path)
    return read_target_list(path, focal_plane).targets


def read_layout(path: str | Path, spec: PositionerSpec | None = None) -> FocalPlane:
    """A focal plane from a configuration file (``INS.POS`` keys) or a CSV layout.

    A configuration file brings its own instrument: it is read on the :data:`MOONS` base
    (beta from its datum, the file's widths, limits and zones) whatever ``spec`` says, since
    its angles only mean something in that convention. ``spec`` is the positioner of a CSV
    layout, which gives centres only (default :data:`~models.geometry.SDSS_V`)."""
    path = Path(path)
    try:
        head = path.read_text(encoding="utf-8", errors="replace")[:65536]
    except OSError as error:
        raise ValueError(f"{path}: cannot read: {error.strerror}") from None
    if "INS.POS" in head:
        return read_configuration(path).focal_plane
    return read_wok_layout(path, SDSS_V if spec is None else spec)
