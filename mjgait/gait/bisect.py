"""Edge search by bisection: the last good and the first bad value of a parameter, to a tolerance.

Every range edge of the package is found this way once a march (a continuation, or steps of a
fixed size) has bracketed it between a good value and a bad one: the studies' stability edges
(:mod:`mjgait.studies.machinery.branches`), the largest floor step survived
(:mod:`mjgait.gait.robustness`) and the explorer's crouch edge (:mod:`mjgait.explore.service`).

:func:`bisection` is the search itself, as a generator, so that a caller that hands its trials to
someone else (a study branch yields its points to the sweep's driver) can run it; :func:`bisect`
drives it with a function.
"""

from __future__ import annotations

from collections.abc import Callable, Generator

__all__ = ["bisection", "bisect"]


def _middle(a: float, b: float) -> float:
    return 0.5 * (a + b)


def bisection(good: float, bad: float, tol: float, *, midpoint: Callable[[float, float], float] = _middle
              ) -> Generator[float, bool, tuple[float, float]]:
    """Halve ``[good, bad]`` (either order) until ``|bad - good| <= tol``.

    Yields each value to try (``midpoint(good, bad)``, by default their mean) and is sent back
    whether it is good; returns (last good, first bad). ``midpoint`` may round, e.g. to keep
    the tried values short in a file.
    """
    while abs(bad - good) > tol:
        m = midpoint(good, bad)
        if (yield m):
            good = m
        else:
            bad = m
    return good, bad


def bisect(is_good: Callable[[float], bool], good: float, bad: float, tol: float, *,
           midpoint: Callable[[float, float], float] = _middle) -> tuple[float, float]:
    """:func:`bisection` with ``is_good(value)`` deciding each trial; (last good, first bad)."""
    search = bisection(good, bad, tol, midpoint=midpoint)
    try:
        m = next(search)
        while True:
            m = search.send(bool(is_good(m)))
    except StopIteration as stop:
        return stop.value
