"""The durable journal of a study: ``points.jsonl``, one finished point per line.

The first line is a header: journal version, study name, engine, solver, solver
options, package version and ``study_hash`` (SHA-256 of the whole parsed study);
``--resume`` refuses a journal whose header differs and says what differs. Each
further line is one record ``{"key": ..., "status": ..., "meta": ..., "params": ...}``, appended,
flushed and fsync'ed, so a Ctrl-C or ``kill -9`` loses no finished point; the
resumed study computes exactly what the uninterrupted one would have
(continuation is deterministic).

Every line ends with a checksum, ``"crc32"``: the CRC-32 (8 hex digits) of the line's object
without it, written as canonical JSON (:func:`canonical`: sorted keys, no spaces), so a digit
changed on disk is seen. A resumed record must also fit the record schema
(:func:`record_problem`: the fields, their types, a key that agrees with its role and parameters)
before the study uses it.

Recovery: a torn last line (no newline: killed mid-write) is trimmed; any other
line that is not a good record (bad JSON, JSON that is not a record, a checksum that does not
match) is skipped, counted and reported (:attr:`Journal.skipped`), and left in the file; its
point is solved again.

Journals of version 2 (written before the checksums) are still resumed: their lines without a
checksum are accepted when they fit the schema (their numbers cannot be verified); the lines
appended to them carry checksums. In a version-3 journal a record line without a checksum is bad.
"""

from __future__ import annotations

import hashlib
import json
import os
import zlib
from pathlib import Path
from typing import Any

from mjgait.studies.machinery.files import Study, StudyError
from mjgait.walker.params import WalkerParams
from mjgait.walker.results import ENERGY_KEYS, MEASURE_KEYS, SECTION_NAMES, Status

__all__ = ["JOURNAL_VERSION", "Journal", "canonical", "checksum", "journal_header", "record_problem"]

JOURNAL_VERSION = 3
#: versions whose journals are resumed (2: lines without checksums)
_READABLE = (2, 3)
_CHECK = "crc32"
_ROLES = ("grid", "edge", "locate")
_STATUSES = frozenset(s.value for s in Status)
_BOOLS = ("periodic", "stable", "knee_locked_by_impact")
_NUMBERS = (*MEASURE_KEYS, *(f"energy_J.{k}" for k in ENERGY_KEYS), "pushoff_direction_deg")
_PARAMS = frozenset(WalkerParams.field_names())
#: the fields whose value is a rule's name (knee_stop, heel_strike) -> their choices
_CHOICES = {n: f.metadata["choices"] for n, f in WalkerParams.__dataclass_fields__.items() if "choices" in f.metadata}


def journal_header(study: Study, *, engine: str, solver: str, options: dict[str, Any]) -> dict[str, Any]:
    """What a journal must match to be resumed."""
    from mjgait._version import __version__ as ver

    text = json.dumps(study.to_dict(), sort_keys=True, default=str)
    return {"journal": JOURNAL_VERSION, "study": study.name, "engine": engine, "solver": solver,
            "solver_options": json.loads(json.dumps(options, sort_keys=True, default=str)),
            "mjgait_version": ver, "study_hash": hashlib.sha256(text.encode()).hexdigest()}


def canonical(obj: dict[str, Any]) -> str:
    """The JSON text a checksum is taken of: sorted keys, no spaces (floats as ``repr``, which a
    JSON reader gives back exactly, so the text of a line read back is the text written)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))


def checksum(obj: dict[str, Any]) -> str:
    """CRC-32 of :func:`canonical` ``(obj)``, 8 hex digits."""
    return f"{zlib.crc32(canonical(obj).encode()):08x}"


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _numbers(x: Any, n: int | None = None) -> bool:
    return isinstance(x, list) and (n is None or len(x) == n) and all(map(_is_number, x))


def _matrix(x: Any) -> bool:
    return x is None or (isinstance(x, list) and all(_numbers(row) for row in x))


def record_problem(obj: Any) -> str | None:
    """Why ``obj`` is not a point record (None: it is one). The schema is that of
    :func:`mjgait.gait.record.gait_record` and ``failed_record`` plus ``key``, ``meta`` (``role``
    "grid", "edge" or "locate", ``branch``) and ``params`` (WalkerParams fields), and the fields the
    solver and the held targets add (``solve_time_s``, ``jacobian``, ``adjusted``, ``carry_jac``,
    ``target_evaluations``); other fields are allowed (they reach neither the CSV nor the solver).
    The key must name the record's role and the values of its parameters
    (``role|name=value|...``, as :mod:`mjgait.studies.machinery.branches` makes it)."""
    if not isinstance(obj, dict):
        return "JSON but not a point record"
    for k in ("key", "status", "reason"):
        if not isinstance(obj.get(k), str):
            return f"JSON but not a point record ('{k}' is not a string)"
    if obj["status"] not in _STATUSES:
        return "bad record: unknown 'status'"
    meta, params = obj.get("meta"), obj.get("params")
    if not isinstance(meta, dict) or meta.get("role") not in _ROLES or not isinstance(meta.get("branch"), str):
        return "bad record: 'meta' needs 'role' (grid, edge or locate) and 'branch'"
    if not isinstance(params, dict) or not all(k in _PARAMS and (_is_number(v) or v in _CHOICES.get(k, ()))
                                               for k, v in params.items()):
        return "bad record: 'params' must map walker parameters to numbers"
    for k in _BOOLS:
        if not isinstance(obj.get(k), bool):
            return f"bad record: '{k}' is not true or false"
    for k in _NUMBERS:
        if not _is_number(obj.get(k)):
            return f"bad record: '{k}' is not a number"
    if not _numbers(obj.get("floquet_abs")):
        return "bad record: 'floquet_abs' is not a list of numbers"
    if obj.get("fixed_point") is not None and not _numbers(obj["fixed_point"], len(SECTION_NAMES)):
        return f"bad record: 'fixed_point' is not {len(SECTION_NAMES)} numbers"
    if "solve_time_s" in obj and not _is_number(obj["solve_time_s"]):
        return "bad record: 'solve_time_s' is not a number"
    if not (_matrix(obj.get("jacobian")) and _matrix(obj.get("carry_jac"))):
        return "bad record: a Jacobian is not a matrix of numbers"
    adj = obj.get("adjusted", {})
    if not isinstance(adj, dict) or not all(k in _PARAMS and _is_number(v) for k, v in adj.items()):
        return "bad record: 'adjusted' must map walker parameters to numbers"
    if "target_evaluations" in obj and not (isinstance(obj["target_evaluations"], int)
                                            and not isinstance(obj["target_evaluations"], bool)):
        return "bad record: 'target_evaluations' is not an integer"
    role, *values = obj["key"].split("|")
    if role != meta["role"] or not values:
        return "bad record: the key does not name the record's role"
    for kv in values:
        name, _, value = kv.partition("=")
        if name not in params or repr(float(params[name])) != value:
            return "bad record: the key does not match the record's parameters"
    return None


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
                fh.write(_line(header))
            return
        try:
            head = json.loads(lines[0])
        except (ValueError, RecursionError):  # bad JSON or bad UTF-8
            head = None
        if not isinstance(head, dict) or "journal" not in head:
            raise StudyError(f"{self.path}: cannot resume: the first line is not a journal header")
        version = head.get("journal")
        if version not in _READABLE:
            raise StudyError(f"{self.path}: cannot resume: journal version {_short(version)}, this run reads "
                             f"{' or '.join(map(str, _READABLE))}")
        if (_CHECK in head or version >= 3) and (_CHECK not in head or _verified(head) is None):
            raise StudyError(f"{self.path}: cannot resume: the header line is damaged (its checksum is missing "
                             "or does not match): replace the journal with --overwrite")
        diff = [k for k in header if k != "journal" and head.get(k) != header[k]]
        if diff:
            what = "; ".join(f"{k}: journal {_short(head.get(k))}, this run {_short(header[k])}" for k in diff)
            raise StudyError(f"{self.path}: cannot resume: journal made by another run ({what})")
        for i, line in enumerate(lines[1:], start=2):
            try:
                obj = json.loads(line)
            except (ValueError, RecursionError):  # bad JSON or bad UTF-8
                self.skipped.append((i, "not JSON"))
                continue
            if isinstance(obj, dict) and _CHECK in obj:
                rec = _verified(obj)
                if rec is None:
                    self.skipped.append((i, "checksum does not match"))
                    continue
            elif version >= 3 and isinstance(obj, dict) and "key" in obj:
                self.skipped.append((i, "no checksum"))
                continue
            else:
                rec = obj
            why = record_problem(rec)
            if why is not None:
                self.skipped.append((i, why))
                continue
            self.records[rec["key"]] = rec

    def _write(self, obj: dict[str, Any]) -> None:
        self._fh.write(_line(obj))
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def add(self, key: str, rec: dict[str, Any]) -> None:
        rec = {"key": key, **rec}
        self.records[key] = rec
        self._write(rec)

    def close(self) -> None:
        self._fh.close()


def _line(obj: dict[str, Any]) -> str:
    """One journal line: ``obj`` with its checksum last."""
    return json.dumps({**obj, _CHECK: checksum(obj)}) + "\n"


def _verified(obj: dict[str, Any]) -> dict[str, Any] | None:
    """``obj`` without its checksum field when the checksum matches, else None."""
    rest = {k: v for k, v in obj.items() if k != _CHECK}
    return rest if isinstance(obj[_CHECK], str) and obj[_CHECK] == checksum(rest) else None


def _short(v: Any) -> str:
    t = json.dumps(v, sort_keys=True, default=str)
    return t if len(t) <= 40 else t[:37] + "..."
