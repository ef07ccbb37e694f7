"""The canonical trajectory log: the execution-neutral 7-column CSV contract.

    time_s,x_m,y_m,z_m,roll_rad,pitch_rad,yaw_rad

Seconds; metres in the local ENU world frame; radians for the roll, pitch, yaw
Euler angles as the vehicle model emits them (tooling.md §12, cubs2.md §11).
The contract says nothing about who produced a log: a simulated mission, a
software- or hardware-in-the-loop run or a flight log adapted outside the
library all look the same here.

Reading is fail-closed. A log is refused, with one line naming the file, the
line and the value, when

* the header lacks one of the seven columns or repeats one (with ``exact=True``
  the header must be exactly the seven columns in order, as :func:`write_log`
  writes it; by default extra columns are accepted and ignored, as the
  comparison tool of tooling.md §10 does);
* a row has a different number of fields than the header, or a value is not a
  number, or is NaN or infinite;
* it has fewer than 2 rows;
* time does not increase strictly.

Every error is a ``ValueError`` (``OSError`` when the file cannot be read).
Writing goes through :mod:`qualification.artifacts`, so a log appears whole or
not at all.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from geometry import checks

from . import artifacts

COLUMNS = ("time_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad")
POSITION_COLUMNS = COLUMNS[1:4]
ANGLE_COLUMNS = COLUMNS[4:7]
MIN_ROWS = 2


def wrap_angle(angle):
    """``angle`` [rad] mapped into [-pi, pi] as ``atan2(sin a, cos a)`` (the reference's wrap)."""
    a = np.asarray(angle, dtype=float)
    return np.arctan2(np.sin(a), np.cos(a))


def _check_time(name: str, time_s: np.ndarray) -> None:
    steps = np.diff(time_s)
    bad = np.flatnonzero(~(steps > 0.0))
    if bad.size:
        k = int(bad[0]) + 1
        raise ValueError(
            f"{name}: time must increase strictly; sample {k} has time_s = {time_s[k]!r} "
            f"after {time_s[k - 1]!r}"
        )


@dataclass(frozen=True)
class TrajectoryLog:
    """One validated log: ``time_s`` (n,), ``position_m`` (n, 3) ENU, ``euler_rad`` (n, 3) roll, pitch, yaw.

    The arrays are read-only; ``n >= 2``, every value is finite and time increases
    strictly. ``source`` names where the log came from (a path, or ``"<arrays>"``)
    and ``sha256`` is the digest of the exact bytes that were parsed ("" when the
    log was built from arrays).
    """

    time_s: np.ndarray
    position_m: np.ndarray
    euler_rad: np.ndarray
    source: str = "<arrays>"
    sha256: str = ""

    def __post_init__(self):
        name = self.source
        t = checks.finite_array(f"{name}: time_s", self.time_s)
        p = checks.finite_array(f"{name}: position_m", self.position_m)
        e = checks.finite_array(f"{name}: euler_rad", self.euler_rad)
        if t.ndim != 1:
            raise ValueError(f"{name}: time_s must be 1-D, got shape {t.shape}")
        n = t.shape[0]
        for label, a in (("position_m", p), ("euler_rad", e)):
            if a.shape != (n, 3):
                raise ValueError(f"{name}: {label} must have shape ({n}, 3), got {a.shape}")
        if n < MIN_ROWS:
            raise ValueError(f"{name}: a trajectory log needs at least {MIN_ROWS} rows, got {n}")
        _check_time(name, t)
        for field, a in (("time_s", t), ("position_m", p), ("euler_rad", e)):
            object.__setattr__(self, field, checks.readonly(a))

    @classmethod
    def from_table(cls, data, source: str = "<arrays>", sha256: str = "") -> "TrajectoryLog":
        """A log from an (n, 7) array in :data:`COLUMNS` order."""
        a = np.asarray(data, dtype=float)
        if a.ndim != 2 or a.shape[1] != len(COLUMNS):
            raise ValueError(f"{source}: expected an (n, {len(COLUMNS)}) table, got shape {a.shape}")
        return cls(a[:, 0], a[:, 1:4], a[:, 4:7], source, sha256)

    @property
    def rows(self) -> int:
        return int(self.time_s.shape[0])

    @property
    def duration_s(self) -> float:
        """Last time minus first time."""
        return float(self.time_s[-1] - self.time_s[0])

    def table(self) -> np.ndarray:
        """The (n, 7) table in :data:`COLUMNS` order."""
        return np.column_stack([self.time_s, self.position_m, self.euler_rad])

    def rebased(self) -> "TrajectoryLog":
        """The same log with time shifted so that the first sample is at 0 s (re-validated)."""
        return TrajectoryLog(self.time_s - self.time_s[0], self.position_m, self.euler_rad, self.source, self.sha256)


def parse_log(text: str, source: str = "<text>", *, exact: bool = False, sha256: str = "") -> TrajectoryLog:
    """Parse the CSV ``text`` of a log; ``ValueError`` naming ``source`` and the line on any defect."""
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as err:
        raise ValueError(f"{source}: not a readable CSV file: {err}") from None
    # Line numbers are the 1-based physical lines of the file (logs hold no quoted newlines);
    # completely blank lines are skipped.
    numbered = [(i, row) for i, row in enumerate(rows, 1) if row and any(cell.strip() for cell in row)]
    expected = ",".join(COLUMNS)
    if not numbered:
        raise ValueError(f"{source}: empty file; expected the header {expected}")
    header_line, header = numbered[0]
    names = [cell.strip() for cell in header]
    if exact and tuple(names) != COLUMNS:
        raise ValueError(f"{source}: line {header_line}: the header must be exactly {expected}, got {','.join(names)}")
    missing = [c for c in COLUMNS if c not in names]
    if missing:
        raise ValueError(
            f"{source}: line {header_line}: the header must contain {expected}; missing {','.join(missing)}"
        )
    repeated = sorted({c for c in names if names.count(c) > 1 and c in COLUMNS})
    if repeated:
        raise ValueError(f"{source}: line {header_line}: the header repeats {','.join(repeated)}")
    index = [names.index(c) for c in COLUMNS]
    body = numbered[1:]
    if len(body) < MIN_ROWS:
        raise ValueError(f"{source}: a trajectory log needs at least {MIN_ROWS} data rows, got {len(body)}")
    data = np.empty((len(body), len(COLUMNS)))
    for r, (line, row) in enumerate(body):
        if len(row) != len(names):
            raise ValueError(f"{source}: line {line}: {len(row)} fields, but the header has {len(names)}")
        for c, (column, k) in enumerate(zip(COLUMNS, index)):
            cell = row[k].strip()
            try:
                value = float(cell)
            except ValueError:
                raise ValueError(f"{source}: line {line}: {column} is not a number: {row[k]!r}") from None
            if not math.isfinite(value):
                raise ValueError(f"{source}: line {line}: {column} must be finite, got {row[k]!r}")
            data[r, c] = value
        if r and not data[r, 0] > data[r - 1, 0]:
            raise ValueError(
                f"{source}: line {line}: time must increase strictly; time_s = {data[r, 0]!r} "
                f"after {data[r - 1, 0]!r}"
            )
    return TrajectoryLog.from_table(data, source, sha256)


def read_log(path, *, exact: bool = False) -> TrajectoryLog:
    """Read and validate the log at ``path`` (see the module notes); the digest covers the bytes parsed."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise OSError(f"{path}: cannot read the trajectory log: {err.strerror or err}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise ValueError(f"{path}: not a UTF-8 text CSV file ({err.reason} at byte {err.start})") from None
    return parse_log(text, str(path), exact=exact, sha256=hashlib.sha256(raw).hexdigest())


def write_log(path, log: TrajectoryLog) -> Path:
    """Write ``log`` atomically with exactly the seven-column header (values to 17 significant digits)."""
    return artifacts.write_csv(path, COLUMNS, log.table())
