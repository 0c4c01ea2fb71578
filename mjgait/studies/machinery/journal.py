"""The durable journal of a study: ``points.jsonl``, one finished point per line.

The first line is a header: journal version, study name, engine, solver, solver
options, package version and ``study_hash`` (SHA-256 of the whole parsed study);
``--resume`` refuses a journal whose header differs and says what differs. Each
further line is one record ``{"key": ..., "status": ..., "meta": ...}``, appended,
flushed and fsync'ed, so a Ctrl-C or ``kill -9`` loses no finished point; the
resumed study computes exactly what the uninterrupted one would have
(continuation is deterministic).

Recovery: a torn last line (no newline: killed mid-write) is trimmed; any other
line that is not a record (bad JSON, JSON that is not a record) is skipped,
counted and reported (:attr:`Journal.skipped`), and left in the file.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

from mjgait.studies.machinery.files import Study, StudyError

__all__ = ["JOURNAL_VERSION", "Journal", "journal_header"]

JOURNAL_VERSION = 2


def journal_header(study: Study, *, engine: str, solver: str, options: dict[str, Any]) -> dict[str, Any]:
    """What a journal must match to be resumed."""
    from mjgait._version import __version__ as ver

    text = json.dumps(study.to_dict(), sort_keys=True, default=str)
    return {"journal": JOURNAL_VERSION, "study": study.name, "engine": engine, "solver": solver,
            "solver_options": json.loads(json.dumps(options, sort_keys=True, default=str)),
            "mjgait_version": ver, "study_hash": hashlib.sha256(text.encode()).hexdigest()}


def _is_record(obj: Any) -> bool:
    return (isinstance(obj, dict) and isinstance(obj.get("key"), str) and isinstance(obj.get("status"), str)
            and isinstance(obj.get("meta"), dict) and isinstance(obj.get("params"), dict))


class Journal:
    """Append-only JSON-lines file, one finished point per line, fsync'ed per line."""

    def __init__(self, path: Path, header: dict[str, Any], *, resume: bool) -> None:
        self.path = path
        self.records: dict[str, dict[str, Any]] = {}
        #: (line number, why) of each line skipped on resume
        self.skipped: list[tuple[int, str]] = []
        if resume and path.exists() and path.stat().st_size > 0:
            self._load(header)
            self._fh = open(path, "a", encoding="utf-8")
        else:
            self._fh = open(path, "w", encoding="utf-8")
            self._write(header)

    def _load(self, header: dict[str, Any]) -> None:
        with open(self.path, "rb") as fh:
            data = fh.read()
        lines = data.split(b"\n")
        torn = lines.pop()  # after the last newline: empty, or a line cut by a kill
        if torn:
            with open(self.path, "r+b") as fh:
                fh.truncate(len(data) - len(torn))
        if not lines:  # killed while writing the header: nothing was journaled yet
            with open(self.path, "w", encoding="utf-8") as fh:
                fh.write(json.dumps(header) + "\n")
            return
        try:
            head = json.loads(lines[0])
        except ValueError:  # bad JSON or bad UTF-8
            head = None
        if not isinstance(head, dict) or "journal" not in head:
            raise StudyError(f"{self.path}: cannot resume: the first line is not a journal header")
        diff = [k for k in header if head.get(k) != header[k]]
        if diff:
            what = "; ".join(f"{k}: journal {_short(head.get(k))}, this run {_short(header[k])}" for k in diff)
            raise StudyError(f"{self.path}: cannot resume: journal made by another run ({what})")
        for i, line in enumerate(lines[1:], start=2):
            try:
                obj = json.loads(line)
            except ValueError:  # bad JSON or bad UTF-8
                self.skipped.append((i, "not JSON"))
                continue
            if not _is_record(obj):
                self.skipped.append((i, "JSON but not a point record"))
                continue
            self.records[obj["key"]] = obj

    def _write(self, obj: dict[str, Any]) -> None:
        self._fh.write(json.dumps(obj) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def add(self, key: str, rec: dict[str, Any]) -> None:
        rec = {"key": key, **rec}
        self.records[key] = rec
        self._write(rec)

    def close(self) -> None:
        self._fh.close()


def _short(v: Any) -> str:
    t = json.dumps(v, sort_keys=True, default=str)
    return t if len(t) <= 40 else t[:37] + "..."
