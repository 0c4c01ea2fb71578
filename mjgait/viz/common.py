"""What every view of a gait needs first: its recorded step, or a clear error saying why there is none."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["require_step"]


def require_step(gait: Any, what: str):
    """The recorded step of ``gait`` (a PeriodicGait or anything with ``.step``, or a step itself).

    Raises ValueError naming the gait's status and reason when it has no periodic
    gait or its step has no trajectory (``what``: e.g. "plot", "export").
    """
    step = getattr(gait, "step", gait)
    if step is None or getattr(gait, "periodic", True) is False:
        status = getattr(gait, "status", "?")
        reason = getattr(gait, "reason", "") or getattr(status, "message", "")
        raise ValueError(f"cannot {what}: no periodic gait ({getattr(gait, 'engine', '?')} engine): "
                         f"status {status}: {reason}")
    if step.q.shape[0] < 2 or not np.isfinite(step.step_time_s):
        raise ValueError(f"cannot {what}: the gait's step has no recorded trajectory")
    return step
