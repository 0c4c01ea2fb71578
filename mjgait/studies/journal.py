"""The durable journal of a study: ``points.jsonl``, one finished point per line.

The first line is a header (journal version, study, engine, solver); each further
line is one record ``{"key": ..., ...}``, appended, flushed and fsync'ed, so a
Ctrl-C or ``kill -9`` loses no finished point. ``resume=True`` replays the
records (continuation is deterministic, so the resumed study computes exactly
what the uninterrupted one would have).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from mjgait.studies.files import StudyError

__all__ = ["JOURNAL_VERSION", "Journal"]

JOURNAL_VERSION = 1


class Journal:
    """Append-only JSON-lines file, one finished point per line, fsync'ed per line."""

    def __init__(self, path: Path, header: dict[str, Any], *, resume: bool) -> None:
        self.path = path
        self.records: dict[str, dict[str, Any]] = {}
        if resume and path.exists():
            self._load(header)
            self._fh = open(path, "a", encoding="utf-8")
        else:
            self._fh = open(path, "w", encoding="utf-8")
            self._write({"journal": JOURNAL_VERSION, **header})

    def _load(self, header: dict[str, Any]) -> None:
        good_end = 0
        with open(self.path, "rb") as fh:
            data = fh.read()
        pos = 0
        first = True
        while pos < len(data):
            nl = data.find(b"\n", pos)
            if nl < 0:
                break  # a partial last line (killed mid-write): dropped below
            try:
                obj = json.loads(data[pos:nl])
            except json.JSONDecodeError:
                break
            if first:
                for k in ("study", "engine", "solver"):
                    if obj.get(k) != header.get(k):
                        raise StudyError(f"{self.path}: cannot resume: journal has {k}={obj.get(k)!r}, "
                                         f"this run has {header.get(k)!r}")
                first = False
            else:
                self.records[obj["key"]] = obj
            pos = good_end = nl + 1
        if good_end < len(data):
            with open(self.path, "r+b") as fh:
                fh.truncate(good_end)
        if first:  # empty journal
            with open(self.path, "w", encoding="utf-8") as fh:
                fh.write(json.dumps({"journal": JOURNAL_VERSION, **header}) + "\n")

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
