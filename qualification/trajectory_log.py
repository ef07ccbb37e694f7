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
  number (a plain decimal: ``[+-]digits[.digits][e[+-]digits]``; Python's ``float``
  would also take ``1_0`` as 10, which is refused), or is NaN or infinite;
* a value is outside its physical range (:data:`RANGES`): ``|time_s| <= 1e10`` s
  (epoch timestamps fit), ``|x_m|, |y_m|, |z_m| <= 1e7`` m (a local ENU frame),
  ``|roll|, |pitch|, |yaw| <= 1e4`` rad (unwrapped angles of long flights fit);
* it has fewer than 2 rows;
* time does not increase strictly.

The reader streams: the file is read in chunks of about 8 MiB of whole lines (hashed
as they are read), each chunk parsed by numpy's C reader (:func:`numpy.loadtxt`) into
the seven columns; a chunk that numpy refuses, or that holds quotes, bare carriage
returns or non-ASCII text, is parsed by the exact line-by-line reader, which names the
first defect. Memory is the seven float columns plus one chunk; a 200 MB log reads in
a few seconds.

Every error is a ``ValueError`` (``OSError`` when the file cannot be read).
Writing goes through :mod:`qualification.artifacts`, so a log appears whole or
not at all.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
import operator
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from geometry import checks

from . import artifacts

COLUMNS = ("time_s", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad")
POSITION_COLUMNS = COLUMNS[1:4]
ANGLE_COLUMNS = COLUMNS[4:7]
MIN_ROWS = 2
RANGES = {"time_s": (1e10, "s"), **{c: (1e7, "m") for c in POSITION_COLUMNS}, **{c: (1e4, "rad") for c in ANGLE_COLUMNS}}
"""The largest magnitude of each column, with its unit."""
NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
"""A number as a log may write it (ASCII digits, no underscores, no hexadecimal)."""
CHUNK_BYTES = 1 << 23
"""The reader parses the file in chunks of about this many bytes of whole lines."""
_COUNT_COMMAS = operator.methodcaller("count", ",")


def _number(value) -> str:
    """A float as a plain number for messages (``0.4``, never ``np.float64(0.4)``)."""
    return repr(float(value))


def _check_values(name: str, table: np.ndarray, lines=None) -> None:
    """Finite and within :data:`RANGES`, column by column of ``table`` (:data:`COLUMNS` order); the first bad
    row (in order, then its first bad column) is named, by its file line when ``lines`` is given."""
    limits = np.array([RANGES[c][0] for c in COLUMNS])
    with np.errstate(invalid="ignore"):
        bad = ~(np.abs(table) <= limits)
    if not bad.any():
        return
    r, c = (int(v) for v in np.argwhere(bad)[0])
    value, column = float(table[r, c]), COLUMNS[c]
    where = f"line {int(lines[r])}: " if lines is not None else f"sample {r}: "
    if not math.isfinite(value):
        raise ValueError(f"{name}: {where}{column} must be finite, got {_number(value)!r}")
    bound, unit = RANGES[column]
    raise ValueError(f"{name}: {where}{column} must be within [-{bound:g}, {bound:g}] {unit}, got {_number(value)}")


def wrap_angle(angle):
    """``angle`` [rad] mapped into [-pi, pi] as ``atan2(sin a, cos a)`` (the reference's wrap)."""
    a = np.asarray(angle, dtype=float)
    return np.arctan2(np.sin(a), np.cos(a))


def _check_time(name: str, time_s: np.ndarray, lines=None, before: float | None = None) -> None:
    """Strictly increasing ``time_s`` (after ``before``, the previous chunk's last time, when given)."""
    t = time_s if before is None else np.concatenate([[before], time_s])
    steps = np.diff(t)
    bad = np.flatnonzero(~(steps > 0.0))
    if bad.size:
        k = int(bad[0]) + 1
        i = k if before is None else k - 1
        where = f"line {int(lines[i])}: " if lines is not None else f"sample {i}: "
        raise ValueError(
            f"{name}: {where}time must increase strictly; time_s = {_number(t[k])} after {_number(t[k - 1])}"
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
        _check_values(name, np.column_stack([t, p, e]))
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

    @classmethod
    def _checked(cls, table: np.ndarray, source: str, sha256: str) -> "TrajectoryLog":
        """A log of an (n, 7) float table the reader has already checked (finite, in range, time increasing,
        n >= 2): the columns are stored as read-only views of it, without checking them again."""
        log = cls.__new__(cls)
        for name, a in (("time_s", table[:, 0]), ("position_m", table[:, 1:4]), ("euler_rad", table[:, 4:7])):
            object.__setattr__(log, name, checks.readonly(a))
        object.__setattr__(log, "source", source)
        object.__setattr__(log, "sha256", sha256)
        return log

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


class _Reader:
    """The incremental parser behind :func:`parse_log` and :func:`read_log`: feed it whole lines in order."""

    def __init__(self, source: str, exact: bool):
        self.source, self.exact = source, exact
        self.names: list[str] | None = None
        self.index: list[int] = []
        self.header_line = 0
        self.tables: list[np.ndarray] = []
        self.lines: list[np.ndarray] = []
        self.rows = 0
        self.last_time: float | None = None

    def _header(self, line: int, text: str) -> None:
        source, expected = self.source, ",".join(COLUMNS)
        names = [cell.strip() for cell in next(csv.reader([text]))]
        if self.exact and tuple(names) != COLUMNS:
            raise ValueError(f"{source}: line {line}: the header must be exactly {expected}, got {','.join(names)}")
        missing = [c for c in COLUMNS if c not in names]
        if missing:
            raise ValueError(f"{source}: line {line}: the header must contain {expected}; missing {','.join(missing)}")
        repeated = sorted({c for c in names if names.count(c) > 1 and c in COLUMNS})
        if repeated:
            raise ValueError(f"{source}: line {line}: the header repeats {','.join(repeated)}")
        self.names, self.header_line = names, line
        self.index = [names.index(c) for c in COLUMNS]

    def feed(self, lines: list[str], first: int) -> None:
        """``lines`` (no line ends) numbered from ``first`` (1-based physical lines)."""
        k = 0
        if self.names is None:
            while k < len(lines) and not lines[k].strip():
                k += 1
            if k == len(lines):
                return
            self._header(first + k, lines[k])
            k += 1
        body = lines[k:] if k else lines
        if all(map(str.strip, body)):  # no blank line: the usual case, numbered in one go
            numbers = range(first + k, first + len(lines))
        else:
            numbers = [first + i for i in range(k, len(lines)) if lines[i].strip()]
            body = [lines[n - first] for n in numbers]
        if not body:
            return
        table = self._fast(body)
        if table is None:
            table = self._exact(body, numbers)
        numbers = np.asarray(numbers, dtype=np.int64)
        _check_values(self.source, table, numbers)
        _check_time(self.source, table[:, 0], numbers, self.last_time)
        self.last_time = float(table[-1, 0])
        self.tables.append(table)
        self.lines.append(numbers)
        self.rows += table.shape[0]

    def _fast(self, body: list[str]) -> np.ndarray | None:
        """numpy's C reader on a chunk of plain lines, or None for the exact reader to name the defect."""
        commas = len(self.names) - 1
        counts = list(map(_COUNT_COMMAS, body))
        if min(counts) != commas or max(counts) != commas:
            return None
        text = "".join(body)
        if not text.isascii() or '"' in text:
            return None
        every = len(self.names) == len(COLUMNS)  # numpy reads faster without usecols
        try:
            table = np.loadtxt(body, delimiter=",", comments=None, usecols=None if every else self.index,
                               dtype=float, ndmin=2)
        except ValueError:
            return None
        if every and self.index != list(range(len(COLUMNS))):
            table = table[:, self.index]
        return table if table.shape == (len(body), len(COLUMNS)) else None

    def _exact(self, body: list[str], numbers: list[int]) -> np.ndarray:
        """The line-by-line reader: every field checked, the first defect named (``ValueError``)."""
        source, width = self.source, len(self.names)
        data = np.empty((len(body), len(COLUMNS)))
        try:
            rows = list(csv.reader(body))
        except csv.Error as err:
            raise ValueError(f"{source}: not a readable CSV file: {err}") from None
        for r, (line, row) in enumerate(zip(numbers, rows)):
            if len(row) != width:
                raise ValueError(f"{source}: line {line}: {len(row)} fields, but the header has {width}")
            for c, (column, k) in enumerate(zip(COLUMNS, self.index)):
                cell = row[k].strip()
                if not NUMBER.fullmatch(cell):
                    raise ValueError(f"{source}: line {line}: {column} is not a number: {row[k]!r}")
                value = float(cell)
                if not math.isfinite(value):
                    raise ValueError(f"{source}: line {line}: {column} must be finite, got {row[k]!r}")
                data[r, c] = value
        return data

    def finish(self, sha256: str) -> TrajectoryLog:
        if self.names is None:
            raise ValueError(f"{self.source}: empty file; expected the header {','.join(COLUMNS)}")
        if self.rows < MIN_ROWS:
            raise ValueError(f"{self.source}: a trajectory log needs at least {MIN_ROWS} data rows, got {self.rows}")
        table = self.tables[0] if len(self.tables) == 1 else np.concatenate(self.tables)
        self.tables.clear()
        return TrajectoryLog._checked(table, self.source, sha256)


def _split(text: str) -> list[str]:
    """Physical lines (``\n``, ``\r\n`` or ``\r`` ends, as the csv module reads them), without their ends."""
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


def parse_log(text: str, source: str = "<text>", *, exact: bool = False, sha256: str = "") -> TrajectoryLog:
    """Parse the CSV ``text`` of a log; ``ValueError`` naming ``source`` and the line on any defect."""
    reader = _Reader(source, exact)
    reader.feed(_split(text[1:] if text.startswith("\ufeff") else text), 1)
    return reader.finish(sha256)


def read_log(path, *, exact: bool = False) -> TrajectoryLog:
    """Read and validate the log at ``path`` (see the module notes), streaming it in chunks; the digest
    covers the bytes read."""
    path = Path(path)
    reader, digest = _Reader(str(path), exact), hashlib.sha256()
    line, offset = 1, 0
    try:
        with open(path, "rb") as fh:
            while True:
                chunk = fh.readlines(CHUNK_BYTES)
                if not chunk:
                    break
                raw = b"".join(chunk)
                digest.update(raw)
                try:
                    text = raw.decode("utf-8")
                except UnicodeDecodeError as err:
                    raise ValueError(f"{path}: not a UTF-8 text CSV file ({err.reason} at byte "
                                     f"{offset + err.start})") from None
                if offset == 0 and text.startswith("\ufeff"):
                    text = text[1:]
                lines = _split(text)
                if lines and lines[-1] == "":
                    lines.pop()
                reader.feed(lines, line)
                line += len(lines)
                offset += len(raw)
    except OSError as err:
        raise OSError(f"{path}: cannot read the trajectory log: {err.strerror or err}") from None
    return reader.finish(digest.hexdigest())


def write_log(path, log: TrajectoryLog) -> Path:
    """Write ``log`` atomically with exactly the seven-column header (values to 17 significant digits)."""
    return artifacts.write_csv(path, COLUMNS, log.table())
