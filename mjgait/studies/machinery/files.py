"""Study definition files (``sweeps/*.toml``): parsing and validation.

A study file is engine-independent. It names the walker parameters held fixed
(``[base]``, any :class:`~mjgait.walker.params.WalkerParams` field) and what varies:

``kind = "sweep"``
    a 1-D continuation along ``[axis]`` from ``axis.start`` (the nominal gait) in
    both directions, each neighbour warm-started from the last fixed point;
``kind = "grid"``
    a 2-D grid: a continuation along ``[rows]`` at ``axis.start`` seeds one
    independent continuation along ``[axis]`` per row value;
``kind = "swing"``
    the swing-leg-only experiments of the discussion (``[swing]``);
``kind = "walk"``
    perturbed walks and robustness measures beyond the paper (``[walk]``,
    :mod:`mjgait.studies.experiments.walk_spec`, run by :mod:`mjgait.studies.experiments.walks`).

Optional tables: ``[targets]`` (hold measures of the reference gait constant by
adjusting parameters per point) and ``[pushoff]`` (push-off direction rule).

Every problem is reported as one line by :class:`StudyError` (the CLIs exit 2), before
anything runs: a study's ``name`` is a slug (it names the output folder ``sweep_out/<name>``),
its numbers are finite floats, its grid has at most ``max_points`` points (at most
:data:`POINT_LIMIT`) and a step no finer than the 12 decimals its values are rounded to.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mjgait.infra.resources import sweeps_dir
from mjgait.studies.experiments.walk_spec import WalkSpecError, parse_walk
from mjgait.walker.params import ParamError, WalkerParams
from mjgait.walker.results import MEASURE_KEYS

__all__ = ["StudyError", "Axis", "Targets", "SwingSpec", "Study", "check_name", "load_study", "parse_study",
           "FIGURE_LABEL", "MAX_POINTS", "POINT_LIMIT", "SWEEPS_DIR"]

#: the study files shipped with the package (the repository's ``sweeps/``).
SWEEPS_DIR = sweeps_dir()

_KINDS = ("sweep", "grid", "swing", "walk")
_TOP_KEYS = {"study", "base", "axis", "rows", "targets", "pushoff", "swing", "walk"}
_STUDY_KEYS = {"name", "kind", "title", "figure", "description", "max_points"}
#: points a study may expand to unless its [study] table raises ``max_points``
MAX_POINTS = 100_000
#: the most points any study may have (the largest ``max_points``): value lists are built in memory
POINT_LIMIT = 100_000_000
#: a study name: it names the output folder and the figure files, so nothing that leaves a folder
_NAME = re.compile(r"[A-Za-z0-9_-]{1,100}")
#: a figure label of the paper ("4", "5a"): part of a figure's file name
FIGURE_LABEL = re.compile(r"[A-Za-z0-9]{1,8}")
#: kinds whose figure carries the study's ``figure`` label (mjgait.studies.machinery.figures.plot_study)
_FIGURE_KINDS = ("sweep", "grid")
#: the finest ``step`` and ``edge_tol``, times the bounds' magnitude when above 1: grid values are
#: rounded to 12 decimals (finer steps would repeat a value, and a bisection would stop moving)
_FINEST = 1e-9
_AXIS_KEYS = {"param", "start", "min", "max", "step", "edge_tol", "max_failures"}
_TARGET_KEYS = {"hold", "adjust", "tol"}
_PUSHOFF_KEYS = {"direction"}
_PUSHOFF_DIRECTIONS = ("hip", "constant")
_SWING_KEYS = {"crouch_deg", "gravity", "hip", "initial_velocity", "duration_s"}
_SWING_HIP = ("gait", "fixed")
_SWING_V0 = ("cyclic", "zero")


class StudyError(ValueError):
    """A study file is malformed; the message is one line naming the file and the key."""


@dataclass(frozen=True)
class Axis:
    """One varied parameter: values ``start ± i*step`` within ``[min, max]`` (units of ``param``).

    ``edge_tol``: bisection tolerance for the edge of the stable range beyond the
    last stable point (None: no bisection). ``max_failures``: consecutive failed
    points that end a continuation branch.
    """

    param: str
    start: float
    min: float
    max: float
    step: float
    edge_tol: float | None = None
    max_failures: int = 2

    def n_up(self) -> int:
        """Values above ``start`` (``start+step, ...`` up to ``max``)."""
        return int(math.floor((self.max - self.start) / self.step + 1e-9))

    def n_down(self) -> int:
        """Values below ``start`` (``start-step, ...`` down to ``min``)."""
        return int(math.floor((self.start - self.min) / self.step + 1e-9))

    def n_values(self) -> int:
        """Number of grid values (``len(self.values())``, counted without building the list)."""
        return self.n_up() + 1 + self.n_down()

    def values_up(self) -> list[float]:
        """``start, start+step, ...`` up to ``max`` (start included)."""
        return [_clean(self.start + i * self.step) for i in range(self.n_up() + 1)]

    def values_down(self) -> list[float]:
        """``start-step, start-2*step, ...`` down to ``min`` (start excluded)."""
        return [_clean(self.start - i * self.step) for i in range(1, self.n_down() + 1)]

    def values(self) -> list[float]:
        """All grid values, ascending."""
        return sorted(self.values_down()) + self.values_up()


@dataclass(frozen=True)
class Targets:
    """Hold the measures ``hold`` at the reference gait's values by adjusting ``adjust``.

    ``tol`` is the relative tolerance on each held measure.
    """

    hold: tuple[str, ...]
    adjust: tuple[str, ...]
    tol: float = 1e-6


@dataclass(frozen=True)
class SwingSpec:
    """A swing-leg experiment from the cyclic swing-start state of each ``crouch_deg`` gait.

    ``gravity``: gravity acts on the swing leg; ``hip``: "gait" (hip and stance leg
    move with the coupled single-support dynamics) or "fixed" (hip held still);
    ``initial_velocity``: "cyclic" or "zero"; ``duration_s``: simulated time limit (s;
    None: the cyclic gait's step time).
    """

    crouch_deg: tuple[float, ...]
    gravity: bool
    hip: str
    initial_velocity: str
    duration_s: float | None = None


@dataclass(frozen=True)
class Study:
    """A parsed, validated study definition."""

    name: str
    kind: str
    title: str
    base: dict[str, Any]
    axis: Axis | None = None
    rows: Axis | None = None
    targets: Targets | None = None
    pushoff_direction: str = "hip"
    swing: SwingSpec | None = None
    figure: str = ""
    #: the [walk] table of a kind "walk" study (mjgait.studies.experiments.walk_spec.WalkSpec)
    walk: Any = None
    description: str = ""
    source: str = ""
    raw: dict[str, Any] = field(default_factory=dict)

    @property
    def varied(self) -> list[str]:
        """The varied parameter names (rows first)."""
        return [a.param for a in (self.rows, self.axis) if a is not None]

    def n_grid_points(self) -> int:
        """Number of nominal grid points (bisection points not counted)."""
        if self.kind == "swing":
            return len(self.swing.crouch_deg) if self.swing else 0
        if self.kind == "walk":
            return self.walk.n_points() if self.walk else 0
        n = self.axis.n_values() if self.axis else 1
        return n * (self.rows.n_values() if self.rows else 1)

    def to_dict(self) -> dict[str, Any]:
        """The definition as read (TOML tables), for the results JSON."""
        return dict(self.raw)


def _clean(x: float) -> float:
    """Round off float noise of ``start + i*step`` (to 12 decimal places)."""
    return float(round(x, 12))


def _num(where: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise StudyError(f"{where}: '{key}' must be a finite number, got {_short(value)}")
    try:
        x = float(value)
    except OverflowError:  # an integer beyond the float range
        raise StudyError(f"{where}: '{key}' must be a finite number, got an integer of about "
                         f"{int(value.bit_length() * math.log10(2)) + 1} digits (beyond 1.8e308)") from None
    if not math.isfinite(x):
        raise StudyError(f"{where}: '{key}' must be a finite number, got {x!r}")
    return x


def _base_value(where: str, key: str, value: Any) -> Any:
    """A [base] value: one of its choices for a field that has them (``knee_stop``), else a number."""
    choices = WalkerParams.__dataclass_fields__[key].metadata.get("choices")
    if choices is None:
        return _num(where, key, value)
    if value not in choices:
        raise StudyError(f"{where}: '{key}' must be one of {', '.join(map(repr, choices))}, got {_short(value)}")
    return value


def _short(value: Any) -> str:
    """``repr(value)`` cut to 60 characters (a message stays one short line)."""
    try:
        r = repr(value)
    except ValueError:  # an integer too long to print
        return "a very long integer"
    return r if len(r) <= 60 else r[:57] + "..."


def check_name(name: Any, where: str = "<study>") -> str:
    """``name`` if it is a study name (1 to 100 letters, digits, '_' or '-'), else :class:`StudyError`.

    The name is the output folder ``sweep_out/<name>`` and part of the figure files' names, so it
    must not be empty, hold a path separator or be '.' or '..'."""
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise StudyError(f"{where}: [study] 'name' must be 1 to 100 letters, digits, '_' or '-' "
                         f"(it names the output folder), got {_short(name)}")
    return name


def _optional_positive(where: str, t: dict, key: str) -> float | None:
    """``t[key]`` as a number > 0, or None when the key is absent."""
    if key not in t:
        return None
    x = _num(where, key, t[key])
    if x <= 0:
        raise StudyError(f"{where}: '{key}' must be > 0, got {x:g}")
    return x


def _check_keys(where: str, table: Any, allowed: set[str], required: set[str] = frozenset()) -> dict:
    if not isinstance(table, dict):
        raise StudyError(f"{where}: must be a table")
    for k in table:
        if k not in allowed:
            raise StudyError(f"{where}: unknown key {_short(k)} (allowed: {', '.join(sorted(allowed))})")
    for k in sorted(required):
        if k not in table:
            raise StudyError(f"{where}: missing key '{k}'")
    return table


def _param_name(where: str, name: Any) -> str:
    """``name`` as a numeric walker parameter: one that a continuation can vary or a target can adjust
    (a switch such as ``straight_leg`` or a named rule is not a number)."""
    if name not in WalkerParams.field_names():
        raise StudyError(f"{where}: unknown walker parameter {_short(name)} (see mjgait.walker.params.WalkerParams)")
    f = next(f for f in dataclasses.fields(WalkerParams) if f.name == name)
    if f.type not in ("float", float):
        raise StudyError(f"{where}: walker parameter {name!r} is not a number (a continuation varies, and a target "
                         "adjusts, numeric parameters only)")
    return name


def _starts(data: dict, base: dict) -> dict[str, float]:
    """The [axis]/[rows] parameters at their start (or min) where they look valid: [base] is checked with
    them; the tables themselves are checked in full afterwards."""
    out = {}
    for name in ("axis", "rows"):
        t = data.get(name)
        if isinstance(t, dict) and t.get("param") in WalkerParams.field_names() and t["param"] not in base:
            x = t.get("start", t.get("min"))
            if isinstance(x, float) and math.isfinite(x) or isinstance(x, int) and not isinstance(x, bool) \
                    and abs(x) < 2 ** 1023:
                out[t["param"]] = float(x)
    return out


def _axis(src: str, name: str, table: Any) -> Axis:
    where = f"{src}: [{name}]"
    t = _check_keys(where, table, _AXIS_KEYS, {"param", "min", "max", "step"})
    param = _param_name(where, t["param"])
    lo, hi, step = (_num(where, k, t[k]) for k in ("min", "max", "step"))
    start = _num(where, "start", t.get("start", lo))
    if step <= 0:
        raise StudyError(f"{where}: 'step' must be > 0, got {step:g}")
    if hi < lo:
        raise StudyError(f"{where}: empty range: max {hi:g} < min {lo:g}")
    if not lo <= start <= hi:
        raise StudyError(f"{where}: 'start' {start:g} lies outside [min, max] = [{lo:g}, {hi:g}]")
    finest = _FINEST * max(1.0, abs(lo), abs(hi))
    if step < finest:
        raise StudyError(f"{where}: 'step' {step:g} is finer than {finest:g} (1e-9, times the bounds' "
                         "magnitude above 1): values are rounded to 12 decimals")
    edge_tol = _optional_positive(where, t, "edge_tol")
    if edge_tol is not None and edge_tol < finest:
        raise StudyError(f"{where}: 'edge_tol' {edge_tol:g} is finer than {finest:g} (1e-9, times the bounds' "
                         "magnitude above 1): the bisection's midpoints are rounded to 12 decimals")
    mf = t.get("max_failures", 2)
    if isinstance(mf, bool) or not isinstance(mf, int) or mf < 1:
        raise StudyError(f"{where}: 'max_failures' must be an integer >= 1, got {mf!r}")
    return Axis(param, start, lo, hi, step, edge_tol, mf)


def _count(t: Any) -> float:
    """Grid values of an [axis]/[rows] table, counted from its numbers (no list is built); inf when
    the count overflows (a subnormal step, bounds near the float range)."""
    try:
        lo, hi, step = (float(t[k]) for k in ("min", "max", "step"))
        start = float(t.get("start", lo))
    except (TypeError, ValueError, KeyError, AttributeError, OverflowError):
        return 1.0  # reported by the table's own checks
    if not (step > 0 and all(map(math.isfinite, (lo, hi, step, start)))) or not lo <= start <= hi:
        return 1.0  # reported by the table's own checks
    up, down = (hi - start) / step, (start - lo) / step
    if not (math.isfinite(up) and math.isfinite(down)):
        return math.inf
    return math.floor(up + 1e-9) + 1.0 + math.floor(down + 1e-9)


def _check_size(source: str, data: dict[str, Any], max_points: int) -> None:
    """Refuse a study of more than ``max_points`` grid points, before any value list is expanded."""
    n = 1.0
    for name in ("axis", "rows"):
        if isinstance(data.get(name), dict):
            n *= _count(data[name])
    if n > max_points:
        many = f"{n:.6g}" if math.isfinite(n) else "too many to count (beyond 1e308)"
        raise StudyError(f"{source}: the study expands to {many} points, more than max_points = {max_points} "
                         f"(raise [study] max_points to allow it, up to {POINT_LIMIT:.0e})")


def parse_study(data: dict[str, Any], *, source: str = "<study>") -> Study:
    """Validate a study table (as from ``tomllib``) into a :class:`Study`.

    Raises :class:`StudyError` with a one-line message naming ``source`` and the key.
    """
    _check_keys(source, data, _TOP_KEYS, {"study"})
    st = _check_keys(f"{source}: [study]", data["study"], _STUDY_KEYS, {"name", "kind"})
    kind = st["kind"]
    if kind not in _KINDS:
        raise StudyError(f"{source}: [study] 'kind' must be one of {', '.join(_KINDS)}, got {kind!r}")
    for k in ("name", "title", "figure", "description"):
        if k in st and not isinstance(st[k], str):
            raise StudyError(f"{source}: [study] '{k}' must be a string")
    check_name(st["name"], source)
    if "figure" in st:
        if kind not in _FIGURE_KINDS:
            raise StudyError(f"{source}: [study] 'figure' is only allowed with kind 'sweep' or 'grid' (the figure "
                             f"of a '{kind}' study is named after the study alone)")
        if not FIGURE_LABEL.fullmatch(st["figure"]):
            raise StudyError(f"{source}: [study] 'figure' must be 1 to 8 letters or digits (a figure of the paper, "
                             f"e.g. \"4\"), got {_short(st['figure'])}")

    max_points = st.get("max_points", MAX_POINTS)
    if isinstance(max_points, bool) or not isinstance(max_points, int) or not 1 <= max_points <= POINT_LIMIT:
        raise StudyError(f"{source}: [study] 'max_points' must be an integer in 1..{POINT_LIMIT} (a study has at "
                         f"most {POINT_LIMIT:.0e} points), got {_short(max_points)}")
    _check_size(source, data, max_points)

    base_t = data.get("base", {})
    _check_keys(f"{source}: [base]", base_t, set(WalkerParams.field_names()))
    base = {k: _base_value(f"{source}: [base]", k, v) for k, v in base_t.items()}
    if kind == "swing" and base.get("knee_stop", "lock") != "lock":
        raise StudyError(f"{source}: [base] knee_stop = {base['knee_stop']!r} is not available in a swing study "
                         "(it ends at the knee strike, where the stop rules part later)")
    try:  # with the varied parameters at their start (a zero push-off is valid only on the slope it is swept on)
        WalkerParams(**{**base, **_starts(data, base)})
    except ParamError as e:
        raise StudyError(f"{source}: [base] {e}") from None

    axis = rows = targets = swing = None
    if kind in ("sweep", "grid"):
        if "axis" not in data:
            raise StudyError(f"{source}: kind '{kind}' needs an [axis] table")
        axis = _axis(source, "axis", data["axis"])
        if kind == "grid":
            if "rows" not in data:
                raise StudyError(f"{source}: kind 'grid' needs a [rows] table")
            rows = _axis(source, "rows", data["rows"])
            if rows.param == axis.param:
                raise StudyError(f"{source}: [rows] and [axis] vary the same parameter {axis.param!r}")
        elif "rows" in data:
            raise StudyError(f"{source}: [rows] is only allowed with kind 'grid'")
        for a in (axis, rows):
            if a is None:
                continue
            if a.param in base:
                raise StudyError(f"{source}: {a.param!r} is both varied and fixed in [base]")
            for v in (a.min, a.max):
                try:
                    WalkerParams(**{**base, a.param: v})
                except ParamError as e:
                    raise StudyError(f"{source}: range of {a.param!r}: {e}") from None
    else:
        for k in ("axis", "rows", "targets", "pushoff"):
            if k in data and not (k == "pushoff" and kind == "swing"):
                raise StudyError(f"{source}: [{k}] is not allowed with kind '{kind}'")
        if kind not in data:
            raise StudyError(f"{source}: kind '{kind}' needs a [{kind}] table")
    for k in ("swing", "walk"):
        if kind != k and k in data:
            raise StudyError(f"{source}: [{k}] is only allowed with kind '{k}'")
    walk = None
    if kind == "walk":  # walk studies (mjgait.studies.experiments.walks)
        try:
            walk = parse_walk(source, data["walk"], base)
        except WalkSpecError as e:
            raise StudyError(str(e)) from None

    if "targets" in data:
        where = f"{source}: [targets]"
        t = _check_keys(where, data["targets"], _TARGET_KEYS, {"hold", "adjust"})
        hold, adjust = t["hold"], t["adjust"]
        if not isinstance(hold, list) or not hold or any(h not in MEASURE_KEYS for h in hold):
            raise StudyError(f"{where}: 'hold' must be a non-empty list of measures from {MEASURE_KEYS}")
        if not isinstance(adjust, list) or len(adjust) != len(hold):
            raise StudyError(f"{where}: 'adjust' must list as many parameters as 'hold' ({len(hold)})")
        for a in adjust:
            _param_name(where, a)
            if a in [x.param for x in (axis, rows) if x is not None]:
                raise StudyError(f"{where}: cannot adjust the varied parameter {a!r}")
            if a not in base:
                raise StudyError(f"{where}: the adjusted parameter {a!r} needs its starting value in [base]")
        if len(set(adjust)) != len(adjust):
            raise StudyError(f"{where}: 'adjust' names a parameter twice")
        tol = _num(where, "tol", t.get("tol", 1e-6))
        if tol <= 0:
            raise StudyError(f"{where}: 'tol' must be > 0")
        targets = Targets(tuple(hold), tuple(adjust), tol)

    direction = "hip"
    if "pushoff" in data:
        t = _check_keys(f"{source}: [pushoff]", data["pushoff"], _PUSHOFF_KEYS)
        direction = t.get("direction", "hip")
        if direction not in _PUSHOFF_DIRECTIONS:
            raise StudyError(f"{source}: [pushoff] 'direction' must be one of {_PUSHOFF_DIRECTIONS}")

    if kind == "swing":
        where = f"{source}: [swing]"
        t = _check_keys(where, data["swing"], _SWING_KEYS,
                        {"crouch_deg", "gravity", "hip", "initial_velocity"})
        cr = t["crouch_deg"]
        if not isinstance(cr, list) or not cr:
            raise StudyError(f"{where}: 'crouch_deg' must be a non-empty list of angles (deg)")
        crs = tuple(_num(where, "crouch_deg", c) for c in cr)
        if not isinstance(t["gravity"], bool):
            raise StudyError(f"{where}: 'gravity' must be true or false")
        if t["hip"] not in _SWING_HIP:
            raise StudyError(f"{where}: 'hip' must be one of {_SWING_HIP}")
        if t["initial_velocity"] not in _SWING_V0:
            raise StudyError(f"{where}: 'initial_velocity' must be one of {_SWING_V0}")
        dur = _optional_positive(where, t, "duration_s")
        swing = SwingSpec(crs, t["gravity"], t["hip"], t["initial_velocity"], dur)

    return Study(
        name=st["name"], kind=kind, title=st.get("title", st["name"]), base=base, axis=axis, rows=rows,
        targets=targets, pushoff_direction=direction, swing=swing, figure=st.get("figure", ""),
        description=st.get("description", ""), source=source, raw=data, walk=walk,
    )


def load_study(path: str | Path) -> Study:
    """Read and validate a study file. Raises :class:`StudyError` (one line) on any problem."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise StudyError(f"{p}: cannot read: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise StudyError(f"{p}: not a UTF-8 text file (byte {e.start})") from None
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, ValueError) as e:  # ValueError: an integer beyond 4300 digits
        raise StudyError(f"{p}: not valid TOML: {e}".replace("\n", " ")[:300]) from None
    except RecursionError:
        raise StudyError(f"{p}: not valid TOML: arrays or tables nested too deeply") from None
    return parse_study(data, source=str(p))
