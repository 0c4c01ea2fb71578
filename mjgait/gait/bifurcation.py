"""Test functions for the edges of a branch of fixed points of a map, and the location of each edge.

Along a branch of fixed points ``v* = S(v*, p)`` of a (hybrid) map, stable motion ends in one of four ways,
each announced by a test function that changes sign between two branch points:

- fold: a real multiplier crosses +1. Test functions: the p-component of the branch tangent (it changes sign
  where p is extremal along the arclength, a limit point) and ``det(J - I)`` (it also changes sign at a branch
  point, where another branch of fixed points crosses this one without p turning).
- period doubling (flip): a real multiplier crosses -1. Test function ``det(J + I)``.
- Neimark-Sacker: a complex pair crosses the unit circle. Test function ``det(C2(J) - I)``, with ``C2(J)`` the
  second compound (bialternate) matrix whose eigenvalues are the products ``lambda_i lambda_j`` (i < j): it
  vanishes when a complex pair has ``|lambda| = 1``. It also vanishes at a neutral saddle (two real multipliers
  with product 1), which is not a bifurcation: the located point is checked for a complex pair on the circle.
- border: a named margin of the hybrid model (a guard or admissibility check, positive = admissible) crosses 0.

Smooth test functions are evaluated on the branch (each trial point is corrected back onto it) and their zero is
located by Illinois regula falsi on the distance ``sigma`` along the first point's tangent. A border beyond which
the map fails has a value on one side only: it is approached from the admissible side by secants of the margin.
A located smooth edge is kept only where its critical multiplier is on +1, -1 or the unit circle to
``multiplier_tol`` and the map is smooth there (forward and backward differences agree): a border collision,
where the Jacobian jumps, makes ``det(J + I)`` change sign without any multiplier passing through -1.

The test functions and the location are mathematics on plain arrays; :mod:`mjgait.gait.arclength` supplies
the trial points on the branch, and :mod:`mjgait.gait.branch_switch` starts the period-2 branch at a located
period doubling.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Edge", "Trial", "KINDS", "compound2", "branch_tests", "crossings", "locate", "make_edge",
           "sorted_multipliers", "json_number", "json_complex", "admissible_end"]

#: the kinds of edge, in the order a report lists them
KINDS = ("fold", "period_doubling", "neimark_sacker", "border")

#: test-function names -> edge kind; margins appear as "border:<margin key>"
_KIND_OF = {"fold": "fold", "fold_det": "fold", "period_doubling": "period_doubling",
            "neimark_sacker": "neimark_sacker"}
_TEST_LABEL = {"fold": "tangent p-component", "fold_det": "det(J-I)", "period_doubling": "det(J+I)",
               "neimark_sacker": "det(C2(J)-I)"}


@dataclass
class Edge:
    """One located event on a branch.

    kind: one of :data:`KINDS`. value: the parameter p there. multiplier: the real part of the critical multiplier
    (fold, period doubling), the modulus of the critical complex pair (Neimark-Sacker), or the spectral radius
    (border: whether the gait was stable when it met the border; where the map has a kink at the border, that of
    the last branch point before it). constraint: the margin key (border), else "".
    v: the fixed point there. tol: the width of the final bracket along the branch (in the (v, p) norm along the
    tangent, and at least its width in p): the distance to the true zero is below it. period: k of ``S^k``.
    s: arclength from the branch start. maps: step-map evaluations used to locate it. test: the test function.
    angle: the argument of the critical pair (Neimark-Sacker), else nan. multipliers: all multipliers there.
    mismatch: the forward/backward difference mismatch of the Jacobian there (0 with the analytic hook, nan for a
    border, located from margin values alone): it estimates the Jacobian's error from the map's noise, so a noisy
    map's smooth edge carries an error of about mismatch over the test function's slope in p on top of tol.
    """

    kind: str
    value: float
    multiplier: float
    constraint: str
    v: np.ndarray
    tol: float
    period: int = 1
    s: float = math.nan
    maps: int = 0
    test: str = ""
    angle: float = math.nan
    multipliers: np.ndarray | None = None
    mismatch: float = math.nan

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able dict (floats, lists; complex multipliers as [re, im] pairs; nan as None)."""
        num = json_number
        return {"kind": self.kind, "value": num(self.value), "multiplier": num(self.multiplier),
                "constraint": self.constraint, "v": [num(x) for x in np.asarray(self.v, dtype=float)],
                "tol": num(self.tol), "period": int(self.period), "s": num(self.s), "maps": int(self.maps),
                "test": self.test, "angle": num(self.angle), "multipliers": json_complex(self.multipliers),
                "mismatch": num(self.mismatch)}


@dataclass
class Trial:
    """A point of the branch on the hyperplane at distance ``sigma`` along the reference tangent.

    g: the test function there, or None where the point is not admissible (the map or its correction failed).
    x: (v, p) on the branch, or None. multipliers: eigenvalues of dS/dv there when they were formed.
    kink: the forward/backward difference mismatch of the Jacobian there (0 when analytic).
    """

    sigma: float
    g: float | None
    x: np.ndarray | None = None
    multipliers: np.ndarray | None = None
    kink: float = 0.0


def json_number(x: float) -> float | None:
    """x as a JSON number: a float, or None where it is not finite (JSON has no nan or inf)."""
    x = float(x)
    return x if math.isfinite(x) else None


def json_complex(z: np.ndarray | None) -> list[list[float | None]] | None:
    """Complex numbers as JSON: [re, im] pairs (None for None)."""
    return None if z is None else [[json_number(w.real), json_number(w.imag)] for w in np.asarray(z)]


def sorted_multipliers(J: np.ndarray) -> np.ndarray:
    """Eigenvalues of J, largest modulus first (complex dtype)."""
    lam = np.linalg.eigvals(np.atleast_2d(J)).astype(complex)
    return lam[np.argsort(-np.abs(lam), kind="stable")]


def compound2(J: np.ndarray) -> np.ndarray:
    """The second compound matrix of J (n >= 2): the 2x2 minors, rows and columns indexed by pairs i < j.

    Its eigenvalues are the products of pairs of J's eigenvalues, so ``det(C2(J) - I)`` vanishes when a complex
    pair of multipliers lies on the unit circle (``lambda * conj(lambda) = 1``)."""
    n = J.shape[0]
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    C = np.empty((len(pairs), len(pairs)))
    for a, (i, j) in enumerate(pairs):
        for b, (k, m) in enumerate(pairs):
            C[a, b] = J[i, k] * J[j, m] - J[i, m] * J[j, k]
    return C


def branch_tests(Jv: np.ndarray, tangent: np.ndarray, margins: dict[str, float]) -> dict[str, float]:
    """The test functions at one branch point: fold (tangent p-component), fold_det, period_doubling,
    neimark_sacker (n >= 2 only) and ``border:<key>`` for each margin. Each changes sign across its edge."""
    n = Jv.shape[0]
    eye = np.eye(n)
    out = {"fold": float(tangent[-1]), "fold_det": float(np.linalg.det(Jv - eye)),
           "period_doubling": float(np.linalg.det(Jv + eye))}
    if n >= 2:
        C = compound2(Jv)
        out["neimark_sacker"] = float(np.linalg.det(C - np.eye(C.shape[0])))
    for key, m in margins.items():
        out[f"border:{key}"] = float(m)
    return out


def crossings(a: dict[str, float], b: dict[str, float]) -> list[str]:
    """Test functions whose sign differs between two consecutive branch points (a zero at b counts; one at a was
    counted in the interval before). ``fold_det`` is dropped where ``fold`` changed sign too: same edge."""
    names = [k for k in a if k in b and math.isfinite(a[k]) and math.isfinite(b[k])
             and a[k] != 0.0 and (a[k] * b[k] < 0.0 or b[k] == 0.0)]
    if "fold" in names and "fold_det" in names:
        names.remove("fold_det")
    return names


def _one_sided_estimate(lo: Trial, prev: Trial | None, slope: float | None) -> float | None:
    """Where the test function's secant (through the last two admissible trials) or its tangent (slope at
    the first point) reaches zero; None when neither is available or it points backwards."""
    if prev is not None and prev.g != lo.g:
        est = lo.sigma - lo.g * (lo.sigma - prev.sigma) / (lo.g - prev.g)
    elif slope is not None and math.isfinite(slope) and slope * lo.g < 0.0:
        est = lo.sigma - lo.g / slope
    else:
        return None
    return est if est > lo.sigma else None


def _candidate(lo: Trial, hi: Trial, fa: float, fb: float, prev: Trial | None, slope: float | None,
               tol: float, bisect: bool) -> float:
    """The next trial's sigma: Illinois regula falsi when both ends have values; from the admissible side
    otherwise (stop just short of the estimated zero, or step just past it once within tol); bisection as the
    safeguard."""
    a, b = lo.sigma, hi.sigma
    if bisect:
        return 0.5 * (a + b)
    if hi.g is not None:
        cand = a - fa * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
        # at least tol/2 from either end: a trial next to an end that already sits on the zero lands on the
        # zero's other side and closes the bracket (regula falsi alone keeps refining that one end)
        cand = min(max(cand, a + 0.5 * tol), b - 0.5 * tol)
    else:
        est = _one_sided_estimate(lo, prev, slope)
        if est is None:
            return 0.5 * (a + b)
        cand = est + 0.5 * tol if est - a <= 0.5 * tol else a + 0.99 * (est - a)
    return cand if a < cand < b else 0.5 * (a + b)


def locate(trial: Callable[[float], Trial], lo: Trial, hi: Trial, *, tol: float, slope: float | None = None,
           max_trials: int = 60) -> tuple[Trial, Trial, str]:
    """Shrink the bracket [lo, hi] (lo.g != 0, hi.g of the other sign or None = inadmissible) around the zero.

    trial(sigma) corrects the branch onto the hyperplane at sigma and evaluates the test function. Stops when
    ``hi.sigma - lo.sigma <= tol`` or a trial hits g == 0 exactly (then lo is hi). slope: dg/dsigma at lo when
    known (a margin's gradient along the tangent), for the first one-sided step. Returns (lo, hi, why) where why
    is "" on success, else why the location stopped early."""
    side = math.copysign(1.0, lo.g)
    fa, fb = lo.g, hi.g
    prev: Trial | None = None
    last = ""
    widths = [hi.sigma - lo.sigma]
    for _ in range(max_trials):
        if hi.sigma - lo.sigma <= tol:
            return lo, hi, ""
        stalled = hi.g is not None and len(widths) >= 3 and widths[-1] > 0.5 * widths[-3]
        tr = trial(_candidate(lo, hi, fa, fb, prev, slope, tol, stalled))
        if tr.g is None and hi.g is not None:
            return lo, hi, f"the branch could not be corrected at sigma={tr.sigma:.3e} inside the bracket"
        if tr.g == 0.0:
            return tr, tr, ""
        if tr.g is not None and tr.g * side > 0.0:
            prev, lo, fa = lo, tr, tr.g
            fb = 0.5 * fb if (last == "lo" and fb is not None) else fb
            last = "lo"
        else:
            hi, fb = tr, tr.g
            fa = 0.5 * fa if last == "hi" else fa
            last = "hi"
        widths.append(hi.sigma - lo.sigma)
    if hi.sigma - lo.sigma <= tol:
        return lo, hi, ""
    return lo, hi, f"bracket {hi.sigma - lo.sigma:.2e} wide after {max_trials} trials"


def _critical(lam: np.ndarray, kind: str, multiplier_tol: float) -> tuple[float, float, float] | None:
    """(reported multiplier, angle, miss) of the critical multiplier for a smooth edge, or None when none
    qualifies (no complex pair for Neimark-Sacker)."""
    if kind == "fold":
        z = lam[np.argmin(np.abs(lam - 1.0))]
        return float(z.real), math.nan, float(abs(z - 1.0))
    if kind == "period_doubling":
        z = lam[np.argmin(np.abs(lam + 1.0))]
        return float(z.real), math.nan, float(abs(z + 1.0))
    pair = lam[np.abs(lam.imag) > multiplier_tol]
    if pair.size == 0:
        return None
    z = pair[np.argmin(np.abs(np.abs(pair) - 1.0))]
    return float(abs(z)), float(abs(np.angle(z))), float(abs(abs(z) - 1.0))


def admissible_end(lo: Trial, hi: Trial) -> Trial:
    """The end of a border's final bracket on the admissible side (margin > 0): lo unless only hi is."""
    return hi if (hi.x is not None and hi.g is not None and hi.g > 0.0 >= lo.g) else lo


def make_edge(name: str, lo: Trial, hi: Trial, *, period: int, s0: float, maps: int, multiplier_tol: float,
              smooth_tol: float) -> Edge | str:
    """The :class:`Edge` for a located zero of test function ``name``, or a note saying why it is not one.

    A border reports the admissible end (see :func:`admissible_end`); a smooth edge reports the end with the
    smaller |g|, whose critical multiplier must lie on its target (+1, -1, unit circle) to ``multiplier_tol``
    where the map is smooth (``kink <= smooth_tol``), else the sign change was a jump (border collision)."""
    border = name.startswith("border:")
    kind = "border" if border else _KIND_OF[name]
    if border:
        pick = admissible_end(lo, hi)
    else:
        pick = lo if (hi.x is None or abs(lo.g) <= abs(hi.g)) else hi
    width = hi.sigma - lo.sigma
    if hi.x is not None and lo.x is not None:
        width = max(width, abs(hi.x[-1] - lo.x[-1]))
    p = float(pick.x[-1])
    lam = pick.multipliers
    common = {"period": period, "s": s0 + pick.sigma, "maps": maps, "multipliers": lam, "tol": float(width)}
    if border:
        rho = math.nan if lam is None else float(np.max(np.abs(lam)))
        return Edge("border", p, rho, name[len("border:"):], pick.x[:-1].copy(), test="margin", **common)
    if pick.kink > smooth_tol:
        return (f"{_TEST_LABEL[name]} changed sign near p={p:.9g} where the map is not smooth "
                f"(difference mismatch {pick.kink:.2e}): a jump of the Jacobian, not a {kind}")
    crit = _critical(lam, kind, multiplier_tol)
    if crit is None or crit[2] > multiplier_tol:
        miss = "no complex pair" if crit is None else f"critical multiplier off by {crit[2]:.2e}"
        return f"{_TEST_LABEL[name]} vanished near p={p:.9g} but {miss}: not a {kind}"
    return Edge(kind, p, crit[0], "", pick.x[:-1].copy(), test=_TEST_LABEL[name], angle=crit[1],
                mismatch=pick.kink, **common)
