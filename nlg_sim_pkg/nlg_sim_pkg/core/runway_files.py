"""Measured runway profiles from files: CSV and ERD, validated line by line, in SI units.

Formats (described for users in config/runways/README.md):

* **CSV** with a header naming a distance column and one or two track columns,
  ``distance_m,left_m,right_m``; each name may end in ``_m``, ``_mm``, ``_ft`` or ``_in`` (its
  unit), or carry no unit when ``units`` ("m" or "ft", CLI ``--units``) says it. Lines starting
  with ``#`` and blank lines are skipped.
* **ERD** (UMTRI's ERD file, the text format ProVAL and ProFAA read and write). UMTRI's
  specification: at least three header lines, the first identifying the file as ERD
  (``ERDFILEV2.00``; ``ERD-FILE`` accepted too), the second the layout of the data, the last
  ``END``; optional keyword lines between, the keyword in columns 1-8 and its values after it.
  As read here: the layout line's numbers (commas or blanks) are NCHAN, NSAMP, three fields not
  used, DX (6th), ...; the keywords used are ``UNITSNAM`` (``UNITS`` too: one unit a channel),
  ``XUNITS`` (the distance unit of DX), ``SCALFACT`` (a factor a channel) and ``SHORTNAM`` (a
  single channel named R... is the right track); others (TITLE, LONGNAME, GENERNAM, XNAME, DATE,
  ...) are skipped. A header without UNITSNAM or XUNITS takes ``units`` (``--units m|ft``) and is
  an error without it: the file does not say its unit. Then NSAMP rows of NCHAN text numbers
  (distance implicit: j DX from the first sample, x = 0 there); binary data (FILE.bin) are not
  read. Channels 1 and 2 are left and right; one channel is one track. The field positions
  beyond NCHAN, NSAMP and DX and the keyword names follow ERD files as written by profile tools
  (LTPP's), since the full text of UMTRI's specification was not at hand.

Every problem is one ValueError line ``FILE:LINE: problem`` (NaN, a non-number, distance not
increasing, a gap or an irregular step, missing columns, unknown units, too few rows).

**One track given:** both wheels run on it (documented choice): the vertical excitation (Eq. 4)
is the file's, the roll excitation (Eqs 5-6) is zero, since a single line carries no cross-slope;
`single_track` says so and the CLI reports it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .roughness_classes import FOOT
from .runway import RunwayProfile
from .sampled_track import band_limited_track

#: metres per unit of the units a column name or an ERD header may carry.
UNITS: dict[str, float] = {"m": 1.0, "mm": 1e-3, "ft": FOOT, "in": FOOT / 12}
_ERD_UNITS = {"M": "m", "METER": "m", "METERS": "m", "METRES": "m", "MM": "mm", "FT": "ft", "FEET": "ft",
              "FOOT": "ft", "IN": "in", "INCH": "in", "INCHES": "in"}
#: ERD header keywords (8 characters) and the spellings of them accepted, to the keyword.
_ERD_KEYWORDS = {**{k: k for k in ("TITLE", "SHORTNAM", "LONGNAME", "UNITSNAM", "GENERNAM", "SCALFACT", "XUNITS",
                                   "XNAME", "DATE", "HISTORY")},
                 "SHORTNAME": "SHORTNAM", "UNITSNAME": "UNITSNAM", "UNITS": "UNITSNAM", "GENERIC": "GENERNAM"}
#: Relative tolerance on the survey step (printed distances are rounded).
STEP_TOLERANCE = 0.01
MIN_SAMPLES = 4


@dataclass(frozen=True, eq=False)
class MeasuredProfile:
    """The samples of a profile file in metres, x = 0 at its first row."""

    source: str  # file path
    step: float  # survey interval dx [m]
    left: np.ndarray  # [m]
    right: np.ndarray  # [m]; the left track again when single_track
    start: float  # distance of the file's first row [m]
    single_track: bool
    track_name: str = "left"  # of a single track: the column it came from ("left" or "right")

    @property
    def length(self) -> float:
        return (self.left.size - 1) * self.step

    def distance(self) -> np.ndarray:
        """Distances of the samples from the first row [m]."""
        return np.arange(self.left.size) * self.step

    def runway_profile(self, cutoff: float, track_spacing: float, extension: str = "none") -> RunwayProfile:
        """The two tracks band-limited at min(cutoff, Nyquist) and resampled (sampled_track.py)."""
        left = band_limited_track(self.left, self.step, cutoff, extension)
        right = left if self.single_track else band_limited_track(self.right, self.step, cutoff, extension)
        return RunwayProfile(left=left, right=right, track_spacing=track_spacing)


def read_profile(path: str | Path, units: str | None = None) -> MeasuredProfile:
    """Read a CSV or ERD profile (ERD if the first line starts with ERD-FILE)."""
    path = Path(path)
    if units is not None and units not in ("m", "ft"):
        raise ValueError(f"{path}: unknown units {units!r} (m or ft)")
    try:
        lines = path.read_text(encoding="utf-8-sig").splitlines()
    except UnicodeDecodeError:
        raise ValueError(f"{path}:1: not a text file") from None
    if lines and lines[0].strip().upper().startswith(("ERDFILE", "ERD-FILE")):
        return _read_erd(path, lines, units)
    return _read_csv(path, lines, units)


def _fail(path: Path, line: int, problem: str) -> ValueError:
    return ValueError(f"{path}:{line}: {problem}")


def _number(path: Path, line: int, column: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise _fail(path, line, f"{column} is not a number ({text.strip()!r})") from None
    if not math.isfinite(value):
        raise _fail(path, line, f"{column} is not a finite number ({text.strip()!r})")
    return value


def _column_unit(path: Path, name: str, units: str | None) -> tuple[str, float]:
    """(quantity, metres per unit) of a CSV column name such as left_ft."""
    quantity, _, suffix = name.strip().lower().rpartition("_")
    if quantity and quantity in ("distance", "left", "right"):
        if suffix not in UNITS:
            raise _fail(path, 1, f"column {name!r}: unknown unit {suffix!r} ({', '.join(UNITS)})")
        if units is not None and UNITS[suffix] != UNITS[units]:
            raise _fail(path, 1, f"column {name!r} is in {suffix}, but --units says {units}")
        return quantity, UNITS[suffix]
    bare = name.strip().lower()
    if bare in ("distance", "left", "right"):
        if units is None:
            raise _fail(path, 1, f"column {name!r} has no unit: name it {bare}_m or {bare}_ft, or give --units m|ft")
        return bare, UNITS[units]
    return bare, math.nan


def _read_csv(path: Path, lines: list[str], units: str | None) -> MeasuredProfile:
    numbered = [(k + 1, text) for k, text in enumerate(lines) if text.strip() and not text.lstrip().startswith("#")]
    if not numbered:
        raise _fail(path, 1, "empty file (expected a header distance_m,left_m,right_m)")
    header_line, header = numbered[0]
    names = [name.strip() for name in header.split(",")]
    columns: dict[str, tuple[int, float]] = {}
    for index, name in enumerate(names):
        quantity, scale = _column_unit(path, name, units)
        if not math.isnan(scale):
            if quantity in columns:
                raise _fail(path, header_line, f"column {quantity!r} given twice")
            columns[quantity] = (index, scale)
    if "distance" not in columns or not ({"left", "right"} & set(columns)):
        raise _fail(path, header_line, f"header needs a distance column and a left and/or right column "
                                       f"(distance_m,left_m,right_m), got {header.strip()!r}")
    wanted = [q for q in ("distance", "left", "right") if q in columns]
    rows: list[list[float]] = []
    line_of_row: list[int] = []
    for line, text in numbered[1:]:
        cells = text.split(",")
        if len(cells) != len(names):
            raise _fail(path, line, f"{len(cells)} fields, the header has {len(names)}")
        rows.append([_number(path, line, names[columns[q][0]], cells[columns[q][0]]) * columns[q][1] for q in wanted])
        line_of_row.append(line)
    data = np.array(rows, dtype=float).reshape(-1, len(wanted))
    step = _check_distance(path, data[:, 0], line_of_row)
    tracks = {q: data[:, i] for i, q in enumerate(wanted)}
    left = tracks.get("left", tracks.get("right"))
    right = tracks.get("right", left)
    assert left is not None and right is not None
    return MeasuredProfile(source=str(path), step=step, left=left, right=right, start=float(data[0, 0]),
                           single_track=len(wanted) == 2, track_name="left" if "left" in tracks else "right")


def _check_distance(path: Path, distance: np.ndarray, line_of_row: list[int]) -> float:
    """The survey step [m]; FILE:LINE errors for too few rows, non-increasing distance, gaps, irregular steps."""
    if distance.size < MIN_SAMPLES:
        raise _fail(path, line_of_row[-1] if line_of_row else 1,
                    f"{distance.size} data rows, at least {MIN_SAMPLES} needed")
    steps = np.diff(distance)
    for k in np.flatnonzero(steps <= 0)[:1]:
        raise _fail(path, line_of_row[k + 1], f"distance {distance[k + 1]:g} m is not greater than the "
                                             f"previous {distance[k]:g} m")
    step = float(np.median(steps))
    for k in np.flatnonzero(np.abs(steps - step) > STEP_TOLERANCE * step)[:1]:
        kind = "a gap of" if steps[k] > step else "an irregular step of"
        raise _fail(path, line_of_row[k + 1], f"{kind} {steps[k]:g} m after {distance[k]:g} m; the sampling step "
                                             f"is {step:g} m (resample the file to a uniform step)")
    return float((distance[-1] - distance[0]) / (distance.size - 1))


def write_csv(path: str | Path, step: float, left: np.ndarray, right: np.ndarray, header_comment: str = "") -> None:
    """Write a two-track profile as distance_m,left_m,right_m (the format read_profile reads)."""
    distance = np.arange(left.size) * step
    comment = "".join(f"# {line}\n" for line in header_comment.splitlines())
    body = "\n".join(f"{x:.4f},{zl:.6f},{zr:.6f}" for x, zl, zr in zip(distance, left, right))
    Path(path).write_text(f"{comment}distance_m,left_m,right_m\n{body}\n", encoding="utf-8")


def _read_erd(path: Path, lines: list[str], units: str | None) -> MeasuredProfile:
    """An ERD file read by its keywords (module docstring, ERD_LAYOUT_FIELDS)."""
    try:
        end = next(k for k, text in enumerate(lines) if text.strip().upper() == "END")
    except StopIteration:
        raise _fail(path, len(lines), "ERD header has no END line") from None
    if end < 2:
        raise _fail(path, end + 1, "ERD header needs its layout line (line 2: NCHAN, NSAMP, ..., DX, ...) before END")
    fields = [f for f in lines[1].replace(",", " ").split()]
    if len(fields) < 6:
        raise _fail(path, 2, f"ERD layout line needs NCHAN, NSAMP, ..., DX (6th field), got {lines[1].strip()!r}")
    try:
        nchan, nsamp = int(fields[0]), int(fields[1])
    except ValueError:
        raise _fail(path, 2, f"NCHAN and NSAMP must be integers, got {fields[0]!r} {fields[1]!r}") from None
    if nchan not in (1, 2):
        raise _fail(path, 2, f"NCHAN must be 1 or 2 (left, right), got {nchan}")
    keywords: dict[str, tuple[int, list[str]]] = {}
    for k in range(2, end):
        keyword, values = _erd_keyword(lines[k])
        if keyword:
            keywords.setdefault(keyword, (k + 1, values))

    def unit_of(keyword: str, count: int) -> list[float]:
        line, values = keywords.get(keyword, (0, []))
        if not values:
            if units is None:
                raise _fail(path, end + 1, f"ERD header has no {keyword} line: the unit is unknown "
                                           f"(add {keyword} or give --units m|ft)")
            return [UNITS[units]] * count
        if len(values) < count:
            raise _fail(path, line, f"{keyword}: {count} units expected, got {' '.join(values)!r}")
        names = [_ERD_UNITS.get(v.upper()) for v in values[:count]]
        for value, name in zip(values, names):
            if name is None:
                raise _fail(path, line, f"{keyword}: unknown unit {value!r} ({', '.join(sorted(_ERD_UNITS))})")
        return [UNITS[name] for name in names if name is not None]

    step = _number(path, 2, "DX", fields[5]) * unit_of("XUNITS", 1)[0]
    if step <= 0:
        raise _fail(path, 2, f"DX (6th field) must be > 0, got {fields[5]!r}")
    scales = unit_of("UNITSNAM", nchan)
    if "SCALFACT" in keywords:
        line, factors = keywords["SCALFACT"]
        scales = [s * _number(path, line, "SCALFACT", f) for s, f in zip(scales, factors[:nchan])]
    values: list[float] = []
    for k in range(end + 1, len(lines)):
        for token in lines[k].replace(",", " ").split():
            values.append(_number(path, k + 1, f"sample {len(values) // nchan + 1}", token))
    if not values and path.with_name(path.name + ".bin").exists():
        raise _fail(path, end + 1, "binary ERD data (FILE.bin) are not read: export the ERD as text")
    if len(values) != nchan * nsamp:
        raise _fail(path, len(lines), f"{len(values)} numbers after END, NCHAN x NSAMP = {nchan * nsamp} expected")
    if nsamp < MIN_SAMPLES:
        raise _fail(path, 2, f"NSAMP = {nsamp}, at least {MIN_SAMPLES} needed")
    data = np.array(values).reshape(nsamp, nchan) * np.array(scales)
    names = [n.upper() for n in keywords.get("SHORTNAM", (0, []))[1][:nchan]]
    right_only = nchan == 1 and bool(names) and names[0].startswith("R")
    left = data[:, 0]
    right = data[:, 1] if nchan == 2 else left
    return MeasuredProfile(source=str(path), step=step, left=left, right=right, start=0.0, single_track=nchan == 1,
                           track_name="right" if right_only else "left")


def _erd_keyword(text: str) -> tuple[str, list[str]]:
    """(keyword, values) of an ERD header line: the keyword in columns 1-8 (UNITSNAMmm mm), or a
    word of its own (UNITS m m, SHORTNAME L R, as some writers put it); "" for a line it is not."""
    words = text.split()
    if words and words[0].upper() in _ERD_KEYWORDS:
        return _ERD_KEYWORDS[words[0].upper()], words[1:]
    column = text[:8].strip().upper()
    return (_ERD_KEYWORDS[column], text[8:].split()) if column in _ERD_KEYWORDS else ("", [])


def write_erd(path: str | Path, step: float, left: np.ndarray, right: np.ndarray, title: str = "") -> None:
    """Write a two-track profile as a text ERD file in metres (keyword header, module docstring)."""
    header = ["ERDFILEV2.00", f"{2:6d},{left.size:8d},{-1:6d},{1:6d},{5:6d},{step:14.6f},{-1:6d},",
              f"{'TITLE':8s}{title or 'nlg-sim profile'}", f"{'SHORTNAM':8s}{'LElev':8s}{'RElev':8s}",
              f"{'UNITSNAM':8s}{'m':8s}{'m':8s}", f"{'XUNITS':8s}m", f"{'XNAME':8s}Distance", "END"]
    body = [f"{zl:15.7E}{zr:15.7E}" for zl, zr in zip(left, right)]
    Path(path).write_text("\n".join(header + body) + "\n", encoding="utf-8")
