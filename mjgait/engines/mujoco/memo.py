"""Step maps already computed, shared by the processes of one sweep (:class:`StepMemo`).

A MuJoCo step map is a pure function of its inputs (the engine resets the data and the
edited model fields at every call, so reruns are bit-exact). In a sweep the points past a
stability edge repeat each other's work: each failing point's solver falls back to a
continuation from the same last stable gait and visits the same intermediate gaits with
the same Newton iterates (in ``sweeps/crouch.toml`` 39 % of all MuJoCo maps were exact
repeats, nearly all of them in the four failed points). The memo returns those maps from a
folder that every worker of the sweep shares, instead of rerunning them; a returned map is
the stored result itself (a fresh unpickled copy), so nothing downstream can change.

Entries are files ``<key>-r.pkl`` (recorded: with the trajectory) or ``<key>-n.pkl`` (not
recorded), written atomically; the key is a SHA-256 of the step's input (section state,
parameters, step options, start state), the engine's options and timestep and the MuJoCo
version. An unrecorded request is answered from a recorded entry too, with its trajectory
dropped (exactly what an unrecorded step returns). The folder belongs to one run of one
sweep (:func:`mjgait.studies.runner.run_study` creates and deletes it): an entry never
outlives the code that computed it.
"""

from __future__ import annotations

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
        for suffix in ("r",) if record else ("n", "r"):
            try:
                with open(os.path.join(self.folder, f"{key}-{suffix}.pkl"), "rb") as fh:
                    res = pickle.load(fh)
            except (OSError, EOFError, pickle.UnpicklingError):
                continue
            if not record and suffix == "r":  # what the unrecorded step returns
                res.t, res.q, res.qd = np.zeros(0), np.zeros((0, 6)), np.zeros((0, 6))
            self.hits += 1
            return res
        self.misses += 1
        return None

    def put(self, key: str, record: bool, res: StepResult) -> None:
        path = os.path.join(self.folder, f"{key}-{'r' if record else 'n'}.pkl")
        try:
            fd, tmp = tempfile.mkstemp(dir=self.folder, suffix=".tmp")
        except OSError:  # the folder is gone (the sweep ended) or not on this machine
            return
        try:
            with os.fdopen(fd, "wb") as fh:
                pickle.dump(res, fh, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, path)
        except OSError:
            try:
                os.unlink(tmp)
            except OSError:
                pass
