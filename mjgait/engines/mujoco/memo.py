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
the MuJoCo version. They hold the step without its trajectory (3 kB instead of 100 kB) and
answer unrecorded requests only (what an unrecorded step returns); a recorded request is always
computed (and stored). In the crouch sweep 421 of the 481 repeats were unrecorded requests
(the continuations' Newton maps); the other 60 were recorded requests for maps first computed
unrecorded, which only storing every trajectory would serve (80 MB for that sweep). The folder
belongs to one run of one sweep (:func:`mjgait.studies.runner.run_study` creates and deletes it):
an entry never outlives the code that computed it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import pickle
import tempfile

import mujoco
import numpy as np

from mjgait.walker.results import StepResult

__all__ = ["StepMemo"]


class StepMemo:
    """A folder of step maps (see the module docstring)."""

    def __init__(self, folder: str) -> None:
        self.folder = str(folder)
        self.hits = 0
        self.misses = 0

    def key(self, engine_config: tuple, v: np.ndarray, params, step_options: dict) -> str:
        """The entry name of a step's input (independent of ``record``)."""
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
        """The unrecorded step of ``key``, or None (not there, or ``record``: always computed)."""
        if record:
            self.misses += 1
            return None
        try:
            with open(os.path.join(self.folder, f"{key}.pkl"), "rb") as fh:
                res = pickle.load(fh)
        except (OSError, EOFError, pickle.UnpicklingError):
            self.misses += 1
            return None
        self.hits += 1
        return res

    def put(self, key: str, record: bool, res: StepResult) -> None:
        """Store ``res`` (a step computed for ``key``), without its trajectory."""
        if record:
            res = dataclasses.replace(res, t=np.zeros(0), q=np.zeros((0, 6)), qd=np.zeros((0, 6)))
        try:
            fd, tmp = tempfile.mkstemp(dir=self.folder, suffix=".tmp")
        except OSError:  # the folder is gone (the sweep ended) or not on this machine
            return
        try:
            with os.fdopen(fd, "wb") as fh:
                pickle.dump(res, fh, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, os.path.join(self.folder, f"{key}.pkl"))
        except OSError:
            try:
                os.unlink(tmp)
            except OSError:
                pass
