"""The campaign journal: one JSON row per finished run, appended as it completes, read back by ``--resume``.

``rows.jsonl`` in the campaign folder gets each row as one line, written with a single ``write`` on a file
opened for appending and flushed to disk (``fsync``) before the next run is counted: an interrupted
campaign keeps every row that finished. A line cut short by the interruption is not a row; :func:`open_journal`
drops it (rewriting the journal atomically without it) before appending again. ``campaign.json`` beside it
records the campaign's fingerprint, so ``--resume`` refuses a folder of another campaign (or of an edited
campaign file, whose draws would differ).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from qualification import artifacts

JOURNAL = "rows.jsonl"
IDENTITY = "campaign.json"


def read_rows(path) -> list[dict]:
    """The complete rows of the journal at ``path`` (a last line cut short is left out)."""
    path = Path(path)
    if not path.exists():
        return []
    rows = []
    for line in path.read_text(encoding="utf-8").splitlines(keepends=True):
        if not line.endswith("\n"):
            break
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            break
    return rows


class Journal:
    """Appends rows to ``<folder>/rows.jsonl`` (module docstring)."""

    def __init__(self, folder: Path):
        self.path = Path(folder) / JOURNAL
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)

    def append(self, row: dict) -> None:
        os.write(self._fd, (json.dumps(row, sort_keys=True) + "\n").encode("utf-8"))
        os.fsync(self._fd)

    def close(self) -> None:
        os.close(self._fd)


def open_journal(folder: Path, identity: dict, resume: bool) -> tuple[Journal, list[dict]]:
    """The journal of the campaign folder ``folder`` and the rows it already holds.

    A new campaign needs a folder without a journal; ``resume`` needs the journal of the same campaign
    (``identity`` equal to the recorded one).
    """
    folder = Path(folder)
    journal, recorded = folder / JOURNAL, folder / IDENTITY
    if resume and recorded.exists():
        known = json.loads(recorded.read_text(encoding="utf-8"))
        if known != identity:
            raise ValueError(f"{folder}: holds campaign {known.get('name')!r} (fingerprint "
                             f"{str(known.get('fingerprint'))[:12]}), not this one ({identity['name']!r}, "
                             f"{identity['fingerprint'][:12]}); --resume continues the same campaign only")
        rows = read_rows(journal)
        complete = "".join(json.dumps(r, sort_keys=True) + "\n" for r in rows)
        if journal.exists() and journal.read_text(encoding="utf-8") != complete:
            artifacts.write_text(journal, complete)
    else:
        if journal.exists() and journal.stat().st_size:
            raise ValueError(f"{folder}: already holds a campaign journal ({JOURNAL}); pass --resume to continue "
                             "it or choose another --out")
        rows = []
        folder.mkdir(parents=True, exist_ok=True)
        artifacts.write_text(recorded, json.dumps(identity, indent=2, sort_keys=True) + "\n")
    return Journal(folder), rows
