"""Step maps already computed, shared by the processes of one sweep (:class:`StepMemo`).

A MuJoCo step map is a pure function of its inputs (the engine resets the data and the
edited model fields at every call, so reruns are bit-exact). In a sweep the points past a
stability edge repeat each other's work: each failing point's solver falls back to a
continuation from the same last stable gait and visits the same intermediate gaits with
the same Newton iterates (in ``sweeps/crouch.toml`` 39 % of all MuJoCo maps were exact
repeats, nearly all of them in the four failed points). The memo returns those maps from a
folder that every worker of the sweep shares, instead of rerunning them; a returned map is
the stored result itself (a fresh unpickled copy), so nothing downstream can change.

Entries are files ``<key>.pkl``, written atomically; the key is a SHA-256 of the step's input
(section state, parameters, step options, start state), the engine's options and timestep and
the MuJoCo version. A missing map is computed recorded (recording costs nothing) and stored
with its trajectory (about 100 kB), so that it answers both kinds of request: an unrecorded one
gets it without the trajectory (exactly what an unrecorded step returns). In the crouch sweep
421 of the 481 repeats were unrecorded requests (the continuations' Newton maps), the other 60
recorded requests (the plain solves' Newton maps) for maps that a continuation had computed
unrecorded. Past ``max_bytes`` written by one process (default 128 MB) entries are stored
without their trajectories and answer unrecorded requests only. The folder belongs to one run
of one sweep (:func:`mjgait.studies.machinery.runner.run_study` creates and deletes it): an entry never
outlives the code that computed it.

The folders are ``mjgait-steps-*`` in the temporary directory (:func:`new_memo_folder`), each with a
file ``owner`` naming the process that made it (PID and start time). A sweep killed with ``kill -9``
cannot delete its folder; :func:`remove_stale_memo_folders` (run as every sweep starts) deletes the
folders of this user whose owner is gone, and those without an ``owner`` file older than an hour.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import pickle
import shutil
import stat
import tempfile
import time

import numpy as np

from mjgait.walker.results import StepResult

__all__ = ["MEMO_PREFIX", "StepMemo", "new_memo_folder", "remove_stale_memo_folders", "unrecorded"]

#: the name prefix of the sweeps' memo folders in the temporary directory
MEMO_PREFIX = "mjgait-steps-"
_OWNER = "owner"
#: a memo folder without an ``owner`` file (made by an older version) is stale after this long (s)
OWNERLESS_STALE_S = 3600.0


class StepMemo:
    """A folder of step maps (see the module docstring)."""

    def __init__(self, folder: str, max_bytes: int = 128 << 20) -> None:
        self.folder = str(folder)
        self.max_bytes = int(max_bytes)
        self.written = 0
        self.hits = 0
        self.misses = 0

    def key(self, engine_config: tuple, v: np.ndarray, params, step_options: dict) -> str:
        """The entry name of a step's input (independent of ``record``)."""
        import mujoco  # here, not at import: the sweeps import this module to clean stale folders

        opts = []
        for k in sorted(step_options):
            x = step_options[k]
            if k == "start" and x is not None:
                x = tuple(np.asarray(a, dtype=float).tobytes() for a in x)
            opts.append((k, repr(x)))
        blob = repr((mujoco.__version__, engine_config, np.asarray(v, dtype=float).tobytes(), repr(params),
                     tuple(opts))).encode()
        return hashlib.sha256(blob).hexdigest()

    def get(self, key: str, record: bool) -> StepResult | None:
        """The step of ``key`` (without its trajectory unless ``record``), or None: not there, or a
        recorded request and the entry has no trajectory."""
        try:
            with open(os.path.join(self.folder, f"{key}.pkl"), "rb") as fh:
                res = pickle.load(fh)
        except (OSError, EOFError, pickle.UnpicklingError):
            res = None
        if res is None or (record and res.t.size == 0):
            self.misses += 1
            return None
        self.hits += 1
        return res if record else unrecorded(res)

    def put(self, key: str, res: StepResult) -> None:
        """Store ``res``, the recorded step of ``key`` (its trajectory dropped past ``max_bytes``)."""
        if self.written >= self.max_bytes:
            res = unrecorded(res)
        try:
            fd, tmp = tempfile.mkstemp(dir=self.folder, suffix=".tmp")
        except OSError:  # the folder is gone (the sweep ended) or not on this machine
            return
        try:
            with os.fdopen(fd, "wb") as fh:
                pickle.dump(res, fh, protocol=pickle.HIGHEST_PROTOCOL)
                self.written += fh.tell()
            os.replace(tmp, os.path.join(self.folder, f"{key}.pkl"))
        except OSError:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def unrecorded(res: StepResult) -> StepResult:
    """``res`` without its trajectory: what the same step returns unrecorded."""
    return dataclasses.replace(res, t=np.zeros(0), q=np.zeros((0, 6)), qd=np.zeros((0, 6)))


def _start_time(pid: int) -> str:
    """The start time of process ``pid`` (clock ticks since boot, Linux), "" where unknown: with the
    PID it names a process even after the PID is reused."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rsplit(b")", 1)[1].split()[19].decode()
    except (OSError, IndexError, UnicodeDecodeError):
        return ""


def _alive(pid: int, start: str) -> bool:
    """Whether process ``pid``, started at ``start`` (:func:`_start_time`), still runs."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, OverflowError):  # no such process, or no such PID at all
        return False
    except PermissionError:  # a process of another user: ours is gone if /proc says so
        pass
    now = _start_time(pid)
    return not (start and now and now != start)


def new_memo_folder() -> str:
    """A new, empty memo folder ``<tmp>/mjgait-steps-*`` owned by this process (its ``owner`` file)."""
    folder = tempfile.mkdtemp(prefix=MEMO_PREFIX)
    pid = os.getpid()
    with open(os.path.join(folder, _OWNER), "w", encoding="ascii") as fh:
        fh.write(f"{pid} {_start_time(pid)}\n")
    return folder


def remove_stale_memo_folders(tmp: str | None = None) -> list[str]:
    """Delete this user's memo folders in ``tmp`` (default: the temporary directory) whose owning
    process is gone, or that have no ``owner`` file and are older than :data:`OWNERLESS_STALE_S`;
    returns their paths. Symbolic links and other users' folders are never touched, nor followed."""
    if not hasattr(os, "getuid") or not shutil.rmtree.avoids_symlink_attacks:
        return []
    tmp = tmp or tempfile.gettempdir()
    removed = []
    try:
        entries = [e for e in os.scandir(tmp) if e.name.startswith(MEMO_PREFIX)]
    except OSError:
        return []
    for e in entries:
        try:
            st = e.stat(follow_symlinks=False)
            if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid():
                continue
            if not _stale(e.path, st):
                continue
            shutil.rmtree(e.path)
            removed.append(e.path)
        except OSError:  # gone meanwhile, or not ours to delete
            continue
    return removed


def _stale(folder: str, st: os.stat_result) -> bool:
    try:
        fd = os.open(os.path.join(folder, _OWNER), os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except FileNotFoundError:
        return time.time() - st.st_mtime > OWNERLESS_STALE_S
    with os.fdopen(fd, "rb") as fh:
        words = fh.read(200).split()
    try:
        pid = int(words[0])
    except (IndexError, ValueError):
        return time.time() - st.st_mtime > OWNERLESS_STALE_S
    start = words[1].decode("ascii", "replace") if len(words) > 1 else ""
    return not _alive(pid, start)
