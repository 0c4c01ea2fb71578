"""The explorer's words for a gait's status: one table, served to the page (``/api/meta``).

The solver's statuses (:class:`mjgait.walker.results.Status`) and their messages are written
for the model; a clinician exploring the page reads what they mean for the walking. The page
shows these words with the status key beside them, so a status can still be looked up.
"""

from __future__ import annotations

from mjgait.walker.results import Status

__all__ = ["STATUS_WORDS", "status_words"]

_WORDS = {
    Status.OK: "a stable periodic gait: it keeps walking, and small disturbances die out",
    Status.STANCE_FOOT_LIFT: "no periodic gait: the stance foot would lift off the floor",
    Status.TRAILING_FOOT_STUCK: "no periodic gait: the trailing foot would not leave the floor after heel strike",
    Status.HEEL_IMPULSE_TENSILE: "no periodic gait: the landing foot would have to pull on the floor",
    Status.FALL: "no periodic gait: the walker falls",
    Status.NO_HEEL_STRIKE: "no periodic gait: the swing foot never lands",
    Status.HIP_BACKWARDS: "no periodic gait: the body stops and moves backwards (not enough forward momentum)",
    Status.TRIPPED: "no periodic gait: the swing foot scuffs the floor and the walker trips",
    Status.CONTACT_OFF_ARC: "no periodic gait: the foot would land beyond its heel or its toe",
    Status.INVALID_STATE: "no periodic gait: in this posture both feet cannot be on the floor at heel strike",
    Status.SIM_ERROR: "no result: the simulation failed",
    Status.NOT_CONVERGED: "no periodic gait found: the solver did not settle on a repeating step (near the edge "
                          "of the walking range)",
    Status.UNSTABLE: "an unstable gait: a repeating step exists, but a small disturbance grows step by step",
    Status.SKIPPED: "not solved: the search had already left the walking range",
    Status.ERROR: "no result: the solver stopped with an error",
    Status.TARGET_NOT_REACHED: "no gait found with the measures asked for",
}
#: status key (a plain string, as in the JSON) -> what it means for the walker, in plain words
STATUS_WORDS: dict[str, str] = {s.value: w for s, w in _WORDS.items()}


def status_words(status: str | None) -> str:
    """The plain words for ``status`` (the key itself for a status this table does not know)."""
    if status is None:
        return ""
    return STATUS_WORDS.get(status, status.replace("_", " "))
