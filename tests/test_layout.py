"""One house: the study modules, one gait flattening, no import cycles, modules under 500 lines."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from mjgait.gait.periodic import PeriodicGait
from mjgait.walker.params import ParamError, WalkerParams
from mjgait.walker.results import ENERGY_KEYS, MEASURE_KEYS, StepResult

PKG = Path(__file__).resolve().parent.parent / "mjgait"


def _imports() -> dict[str, set[str]]:
    """Module -> mjgait modules it imports anywhere (top level or inside functions)."""
    graph: dict[str, set[str]] = {}
    for f in PKG.rglob("*.py"):
        mod = ".".join(f.relative_to(PKG.parent).with_suffix("").parts).removesuffix(".__init__")
        deps: set[str] = set()
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                deps.add(node.module)
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names)
        graph[mod] = {d for d in deps if d.startswith("mjgait") and d != mod}
    return graph


def test_no_import_cycles_lazy_imports_included() -> None:
    graph = _imports()
    state: dict[str, int] = {}

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for d in graph.get(m, ()):
            if d not in graph:
                continue
            if state.get(d) == 1:
                pytest.fail("import cycle: " + " -> ".join([*path[path.index(d):], d]) if d in path
                            else f"import cycle through {d}")
            if d not in state:
                visit(d, [*path, d])
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m, [m])


def test_study_modules_are_small() -> None:
    """Every module of the package stays readable at once: at most 500 lines."""
    for f in sorted(PKG.rglob("*.py")):
        assert len(f.read_text().splitlines()) <= 500, f


def _gait(periodic: bool = True, stable: bool = True) -> PeriodicGait:
    p = WalkerParams(crouch_deg=5.0)
    step = StepResult("analytic", p, "ok", "", np.zeros(3), knee_locked_by_impact=True,
                      pushoff_direction_deg=12.5, extra={"pushoff_direction_deg": -99.0})
    m = {k: float(i) for i, k in enumerate(MEASURE_KEYS)}
    m["energy_J"] = {k: 1.0 + i for i, k in enumerate(ENERGY_KEYS)}
    return PeriodicGait(p, "analytic", "ok", periodic, stable, np.array([0.1, 0.2, 0.3]), 1e-12, 3,
                        floquet=np.array([0.5, -0.9, 0.1j]) if stable else np.array([1.2, 0.3, 0.1]),
                        step=step, measures=m)


def test_one_record_for_cli_sweep_and_paper() -> None:
    from mjgait.gait.record import gait_json, gait_record
    from mjgait.studies.report.paper import _flat

    g = _gait()
    rec = gait_record(g)
    assert rec["pushoff_direction_deg"] == 12.5  # the typed field, never step.extra
    assert rec["floquet_abs"] == [0.9, 0.5, 0.1] and rec["knee_locked_by_impact"] is True
    js = gait_json(g)
    assert all(js[k] == rec[k] for k in MEASURE_KEYS)
    assert js["energy_J"] == {k: rec[f"energy_J.{k}"] for k in ENERGY_KEYS}
    assert js["floquet_abs"] == rec["floquet_abs"] and js["knee_locked_by_impact"] is True
    assert set(js) >= {"engine", "params", "periodic", "stable", "status", "reason", "fixed_point", "residual",
                       "solve_time_s"}
    flat = _flat(g)
    assert all(flat[k] == rec[k] for k in rec if isinstance(rec[k], float))
    assert flat["pushoff_swing_share"] == rec["energy_J.pushoff_swing_leg"] / rec["energy_J.pushoff"]
    un = gait_record(_gait(stable=False))
    assert un["status"] == "unstable" and "1.2" in un["reason"]
    assert gait_json(_gait(stable=False))["status"] == "ok"  # the CLI reports the solver's own status


def test_floquet_columns_and_read_back(tmp_path: Path) -> None:
    from sweep_doubles import SYN

    from mjgait.studies.machinery.files import parse_study
    from mjgait.studies.machinery.runner import run_study
    from mjgait.studies.machinery.tables import read_results

    st = parse_study({"study": {"name": "f", "kind": "sweep"},
                      "axis": {"param": "crouch_deg", "min": 0.0, "max": 1.0, "step": 1.0}})
    oc = run_study(st, solver=SYN, out_dir=tmp_path, workers=1, progress=False)
    head = oc.csv_path.read_text().splitlines()[0].split(",")
    assert "floquet_abs" not in head and {"floquet_abs_1", "floquet_abs_2", "floquet_abs_3"} <= set(head)
    rows = read_results(oc.csv_path)
    assert rows[0]["floquet_abs"] == [0.5, 0.3]  # the synthetic solver's two multipliers, list again


def test_paper_unknown_study_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from mjgait.cli.paper import main

    assert main(["--out", str(tmp_path / "p"), "--only", "crouch", "nosuch"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'nosuch'" in err[0]
    assert not (tmp_path / "p").exists()


def test_trend_flat_zero_row_is_not_a_failure() -> None:
    from mjgait.studies.report.paper import _trend

    rows = [{"status": "ok", "p": 1.0, "crouch_deg": c, "delta_kfs_deg": d}
            for c, d in ((0, 10.0), (1, 4.0), (2, 0.0), (3, 0.0), (4, 1e-9))]
    assert _trend(rows, "p")["all_monotone"]  # reaches 0 and stays (1e-9 deg of round-off)
    rows.append({"status": "ok", "p": 1.0, "crouch_deg": 5, "delta_kfs_deg": 0.01})
    assert not _trend(rows, "p")["all_monotone"]  # a real rise


def test_cli_ranges_from_param_metadata() -> None:
    from mjgait.cli.run import build_parser

    text = build_parser().format_help()
    assert "0 <= DEG < 60 deg" in text and "0 < NS <= 400 N s" in text and "0 <= NM_PER_RAD <= 100" in text


def test_params_numbers_only_and_exact_out_of_range_value() -> None:
    with pytest.raises(ParamError, match="must be a number"):
        WalkerParams(crouch_deg="10")
    with pytest.raises(ParamError, match=r"= 400\.0000001 is out of range"):
        WalkerParams(pushoff_Ns=400.0000001)
    assert WalkerParams(crouch_deg=np.float64(3)).crouch_deg == 3.0


def test_find_gait_rejects_nan_pushoff_angle() -> None:
    from mjgait.gait.continuation import find_gait

    with pytest.raises(ValueError, match="pushoff_angle_rad"):
        find_gait(WalkerParams(), pushoff_angle_rad=math.nan)


def test_contour_levels_are_round_and_cover_the_data() -> None:
    """Contour levels at round values (a multiple of 1, 2, 2.5 or 5 x 10^k), not 35.14 or 29.28."""
    import numpy as np

    from mjgait.studies.machinery.figures import contour_levels

    for values, symmetric in ((np.array([0.0, 38.38]), False), (np.array([-0.96, 2.40]), True),
                              (np.array([1.19, 22.04, 4.04]), False), (np.array([5.0, 5.0]), False)):
        lv = contour_levels(values, symmetric=symmetric)
        assert lv[0] <= values.min() and lv[-1] >= values.max()
        step = float(np.median(np.diff(lv)))
        mant = step / 10 ** np.floor(np.log10(step) + 1e-9)
        assert any(abs(mant - m) < 1e-6 for m in (1, 2, 2.5, 5)), step
        np.testing.assert_allclose(lv / step, np.round(lv / step), atol=1e-6)  # multiples of the step
        if symmetric:
            assert np.isclose(lv[0], -lv[-1])
