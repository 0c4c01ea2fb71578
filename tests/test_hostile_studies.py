"""Hostile study files and journals, with the synthetic solver (tests/sweep_doubles.py).

Every hostile study file ends in one line and exit 2 before anything is simulated or written;
every damaged journal line is skipped, counted and solved again, and the resumed CSV is byte
for byte the uninterrupted run's. Output folders: tests/test_study_folders.py.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import pytest
from sweep_doubles import SYN, finished_reference

from mjgait.cli.sweep import main
from mjgait.studies.machinery.files import POINT_LIMIT, StudyError, load_study, parse_study
from mjgait.studies.machinery.journal import checksum
from mjgait.studies.machinery.runner import run_study

BIG = "9" * 400  # a TOML integer beyond the float range

SWEEP = """
[study]
name = "{name}"
kind = "sweep"
{study}
[base]
{base}
[axis]
param = "crouch_deg"
start = {start}
min = {min}
max = {max}
step = {step}
edge_tol = {edge_tol}
{extra}
"""
SWEEP_ARGS = dict(name="h", study="", base="", start="0.0", min="0.0", max="30.0", step="2.0", edge_tol="0.5",
                  extra="")

GRID = """
[study]
name = "g"
kind = "grid"
[rows]
param = "pushoff_Ns"
start = 40.0
min = 36.0
max = 44.0
step = {rstep}
[axis]
param = "crouch_deg"
start = 0.0
min = 0.0
max = 30.0
step = 2.0
{extra}
"""

SWING = """
[study]
name = "{name}"
kind = "swing"
{study}
[swing]
crouch_deg = [{crouch}]
gravity = false
hip = "gait"
initial_velocity = "cyclic"
{extra}
"""

WALK = """
[study]
name = "w"
kind = "walk"
[walk]
measure = "gsn"
engines = ["analytic"]
crouch_deg = [{crouch}]
pushoff_Ns = [40.0]
steps = {steps}
"""


def _sweep(**kw: str) -> str:
    return SWEEP.format(**{**SWEEP_ARGS, **kw})


#: (case, study file text, a word the one-line message must hold)
HOSTILE = [
    # names: the output folder sweep_out/<name>
    ("absolute name", _sweep(name="/tmp/mjgait-hostile-abs"), "'name'"),
    ("parent name", _sweep(name="../../x"), "'name'"),
    ("empty name", _sweep(name=""), "'name'"),
    ("dot name", _sweep(name="."), "'name'"),
    ("dot-dot name", _sweep(name=".."), "'name'"),
    ("name with a slash", _sweep(name="a/b"), "'name'"),
    ("name with a space", _sweep(name="a b"), "'name'"),
    ("name with a newline", _sweep(name="a\\nb"), "'name'"),
    ("name with a NUL", _sweep(name="a\\u0000b"), "'name'"),
    ("non-ASCII name", _sweep(name="crouch\u00e9"), "'name'"),
    ("101-character name", _sweep(name="x" * 101), "'name'"),
    ("name not a string", _sweep(name="x").replace('name = "x"', "name = 3"), "'name'"),
    ("swing study, parent name", SWING.format(name="../s", study="", crouch="0.0", extra=""), "'name'"),
    ("walk study, absolute name", WALK.format(crouch="0.0", steps="5").replace('"w"', '"/tmp/w"'), "'name'"),
    # numbers
    ("subnormal step", _sweep(step="1e-320"), "max_points"),
    ("step finer than the rounding", _sweep(max="1e-10", step="1e-12", edge_tol="1e-9"), "'step'"),
    ("bounds at the float range", _sweep(min="-1.7e308", max="1.7e308", start="0.0"), "max_points"),
    ("max at the float range", _sweep(max="1.7e308"), "max_points"),
    ("bounds at the float range, start at min", _sweep(min="-1.7e308", max="1.7e308", start="-1.7e308"),
     "max_points"),
    ("400-digit max", _sweep(max=BIG), "'max'"),
    ("400-digit step", _sweep(step=BIG), "'step'"),
    ("400-digit start", _sweep(start=BIG), "'start'"),
    ("negative 400-digit min", _sweep(min="-" + BIG), "'min'"),
    ("400-digit edge_tol", _sweep(edge_tol=BIG), "'edge_tol'"),
    ("edge_tol finer than the rounding", _sweep(edge_tol="1e-15"), "'edge_tol'"),
    ("400-digit base value", _sweep(base=f"pushoff_Ns = {BIG}"), "'pushoff_Ns'"),
    ("5000-digit integer", _sweep(max="9" * 5000), "TOML"),
    ("nan step", _sweep(step="nan"), "'step'"),
    ("infinite max", _sweep(max="inf"), "'max'"),
    ("max_points 2^63-1, tiny step", _sweep(study="max_points = 9223372036854775807", step="1e-8"), "max_points"),
    ("400-digit max_points", _sweep(study=f"max_points = {BIG}"), "max_points"),
    ("max_points above the limit", _sweep(study=f"max_points = {POINT_LIMIT + 1}"), "max_points"),
    ("max_points 0", _sweep(study="max_points = 0"), "max_points"),
    ("max_points true", _sweep(study="max_points = true"), "max_points"),
    ("huge max_failures", _sweep(extra=f"max_failures = {BIG}"), None),  # an integer: allowed
    ("grid, subnormal row step", GRID.format(rstep="1e-320", extra=""), "max_points"),
    ("grid, 400-digit row step", GRID.format(rstep=BIG, extra=""), "'step'"),
    ("targets adjust the rows parameter", GRID.format(rstep="4.0", extra="[targets]\nhold = [\"speed_m_s\"]\n"
                                                                          "adjust = [\"pushoff_Ns\"]"), "adjust"),
    ("targets adjust one parameter twice", _sweep(base="pushoff_Ns = 40.0", extra=(
        "[targets]\nhold = [\"speed_m_s\", \"step_length_m\"]\nadjust = [\"pushoff_Ns\", \"pushoff_Ns\"]")), "twice"),
    ("400-digit targets tol", _sweep(base="pushoff_Ns = 40.0", extra=f"[targets]\nhold = [\"speed_m_s\"]\n"
                                     f"adjust = [\"pushoff_Ns\"]\ntol = {BIG}"), "'tol'"),
    ("adjusted parameter without a start", _sweep(extra="[targets]\nhold = [\"speed_m_s\"]\n"
                                                        "adjust = [\"pushoff_Ns\"]"), "[base]"),
    ("swing, 400-digit crouch", SWING.format(name="s", study="", crouch=BIG, extra=""), "crouch_deg"),
    ("swing, 400-digit duration", SWING.format(name="s", study="", crouch="0.0", extra=f"duration_s = {BIG}"),
     "duration_s"),
    ("walk, 400-digit crouch", WALK.format(crouch=BIG, steps="5"), "crouch_deg"),
    ("walk, 400-digit steps", WALK.format(crouch="0.0", steps=BIG), "steps"),
    # the figure label: part of a file name, and only sweep and grid figures carry it
    ("figure with a path", _sweep(study='figure = "../../x"'), "'figure'"),
    ("figure of a swing study", SWING.format(name="s", study='figure = "4"', crouch="0.0", extra=""), "'figure'"),
    # structure
    ("unknown key with a newline", _sweep(extra='"a\\nb" = 1'), "unknown key"),
    ("arrays nested 100000 deep", _sweep(extra="x = " + "[" * 100000 + "]" * 100000), "TOML"),
]


@pytest.mark.parametrize("case,text,word", HOSTILE, ids=[c for c, _, _ in HOSTILE])
def test_hostile_study_is_one_line_before_anything_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                        monkeypatch: pytest.MonkeyPatch, case, text, word) -> None:
    f = tmp_path / "hostile.toml"
    f.write_text(text, encoding="utf-8")
    if word is None:  # accepted: it parses
        load_study(f)
        return
    with pytest.raises(StudyError) as e:
        load_study(f)
    msg = str(e.value)
    assert "\n" not in msg and word in msg, msg
    if not case.startswith("walk, "):  # [walk] tables are checked by walk_spec, which echoes the value whole
        assert len(msg) < 400, msg
    monkeypatch.chdir(tmp_path)  # sweep_out/<name> would be made here
    t0 = time.monotonic()
    assert main([str(f), "--solver", SYN, "--workers", "1", "--no-progress"]) == 2
    assert time.monotonic() - t0 < 5  # s: refused at once, no list of values built
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert not (tmp_path / "sweep_out").exists() and not Path("/tmp/mjgait-hostile-abs").exists()


def test_every_hostile_case_counted() -> None:
    """The report's count: every case above is refused (or accepted) without a traceback."""
    assert len(HOSTILE) == 49


def test_point_limit_allows_a_study_of_that_size() -> None:
    """max_points may be raised up to POINT_LIMIT (10^8); counting the points builds no list."""
    st = parse_study({"study": {"name": "big", "kind": "sweep", "max_points": POINT_LIMIT},
                      "axis": {"param": "crouch_deg", "min": 0.0, "max": 50.0, "step": 1e-6}})
    t0 = time.monotonic()
    assert st.n_grid_points() == 50_000_001 and time.monotonic() - t0 < 0.1  # s: arithmetic, not a list


def test_names_are_slugs() -> None:
    for ok in ("crouch", "a-b_C9", "-x", "x" * 100):
        assert parse_study({"study": {"name": ok, "kind": "sweep"}, "axis": {
            "param": "crouch_deg", "min": 0.0, "max": 1.0, "step": 1.0}}).name == ok


def test_run_study_refuses_a_hand_made_bad_name(tmp_path: Path) -> None:
    import dataclasses

    st = parse_study({"study": {"name": "ok", "kind": "sweep"},
                      "axis": {"param": "crouch_deg", "min": 0.0, "max": 1.0, "step": 1.0}})
    with pytest.raises(StudyError, match="'name'"):
        run_study(dataclasses.replace(st, name="../escape"), solver=SYN, workers=1, progress=False)
    assert not (tmp_path.parent / "escape").exists()


# ---- journals ------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def ref(tmp_path_factory: pytest.TempPathFactory) -> dict:
    return finished_reference(tmp_path_factory.mktemp("ref"))


def _resume(ref: dict, tmp_path: Path, lines: list[bytes]):
    out = tmp_path / "o"
    out.mkdir()
    (out / "points.jsonl").write_bytes(b"\n".join(lines) + b"\n")
    oc = run_study(load_study(ref["file"]), solver=SYN, out_dir=out, workers=1, progress=False, resume=True)
    assert (out / "results.csv").read_bytes() == ref["csv"]
    return oc


def _edit(line: bytes, fix_checksum: bool = True, **changes) -> bytes:
    obj = json.loads(line)
    obj.pop("crc32")
    obj.update(changes)
    if fix_checksum:
        obj["crc32"] = checksum(obj)
    return json.dumps(obj).encode()


def test_journal_lines_carry_a_checksum(ref: dict) -> None:
    for line in ref["lines"]:
        obj = json.loads(line)
        c = obj.pop("crc32")
        assert c == checksum(obj) and len(c) == 8


@pytest.mark.parametrize("change,why", [
    ({"meta": {}}, "'meta'"),
    ({"params": {"crouch_deg": "abc"}}, "'params'"),
    ({"fixed_point": "xyz"}, "'fixed_point'"),
    ({"fixed_point": [1.0, 2.0]}, "'fixed_point'"),
    ({"floquet_abs": "0.5"}, "'floquet_abs'"),
    ({"status": "fine"}, "'status'"),
    ({"stable": "yes"}, "'stable'"),
    ({"speed_m_s": None}, "'speed_m_s'"),
    ({"meta": {"role": "edge", "branch": "start"}}, "key"),
    ({"params": {"pushoff_Ns": 40.0, "crouch_deg": 99.0}}, "key"),
    ({"jacobian": [["a"]]}, "Jacobian"),
])
def test_bad_record_is_skipped_and_solved_again(ref: dict, tmp_path: Path, change: dict, why: str) -> None:
    lines = list(ref["lines"])
    lines[3] = _edit(lines[3], **change)  # a valid checksum: the schema catches it
    oc = _resume(ref, tmp_path, lines)
    assert [n for n, _ in oc.skipped_lines] == [4] and why in oc.skipped_lines[0][1], oc.skipped_lines
    assert oc.n_solved == 1 and len(oc.records) == ref["n"]


def test_flipped_digit_is_caught_by_the_checksum(ref: dict, tmp_path: Path) -> None:
    lines = list(ref["lines"])
    i = lines[5].index(b'"speed_m_s": 0.') + len(b'"speed_m_s": 0.')  # the first decimal of a speed
    flipped = lines[5][:i] + (b"1" if lines[5][i:i + 1] != b"1" else b"2") + lines[5][i + 1:]
    assert flipped != lines[5] and json.loads(flipped)["key"] == json.loads(lines[5])["key"]
    lines[5] = flipped
    lines.insert(7, _edit(lines[7], fix_checksum=False))  # and a line without its checksum
    oc = _resume(ref, tmp_path, lines)
    assert oc.skipped_lines == [(6, "checksum does not match"), (8, "no checksum")]


def test_version_2_journal_without_checksums_is_resumed(ref: dict, tmp_path: Path) -> None:
    def v2(line: bytes) -> bytes:
        obj = json.loads(line)
        obj.pop("crc32")
        if "journal" in obj:
            obj["journal"] = 2
        return json.dumps(obj).encode()

    lines = [v2(ln) for ln in ref["lines"][:30]]
    oc = _resume(ref, tmp_path, lines)
    assert oc.skipped_lines == [] and oc.n_resumed == 29 and oc.n_solved == ref["n"] - 29
    # a version-2 line is still checked against the schema, and the lines appended carry checksums
    appended = (tmp_path / "o" / "points.jsonl").read_bytes().split(b"\n")[30:-1]
    assert appended and all(b'"crc32"' in ln for ln in appended)
    lines[4] = v2(_edit(ref["lines"][4], params={"pushoff_Ns": 40.0, "crouch_deg": 7.0}))
    shutil.rmtree(tmp_path / "o")
    oc = _resume(ref, tmp_path, lines)
    assert [n for n, _ in oc.skipped_lines] == [5]


def test_damaged_header_is_refused_in_one_line(ref: dict, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lines = list(ref["lines"])
    head = json.loads(lines[0])
    h = head["study_hash"]
    lines[0] = lines[0].replace(h.encode(), (h[:-1] + ("0" if h[-1] != "0" else "1")).encode())
    out = tmp_path / "o"
    out.mkdir()
    (out / "points.jsonl").write_bytes(b"\n".join(lines) + b"\n")
    before = (out / "points.jsonl").read_bytes()
    assert main([str(ref["file"]), "--solver", SYN, "--out", str(out), "--workers", "1", "--resume",
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "damaged" in err, err
    assert (out / "points.jsonl").read_bytes() == before
