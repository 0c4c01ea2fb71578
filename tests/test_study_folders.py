"""Output folders of studies, with the synthetic solver (tests/sweep_doubles.py): an ``--overwrite``
killed at any moment never leaves a journal beside another run's results; no lock file stays; the
progress bar counts what the summary counts; the study listing names the figures written.
"""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path

import pytest
from sweep_doubles import SAFE_STUDY, SYN, finished_reference

from mjgait.cli.sweep import main
from mjgait.studies.machinery import runner
from mjgait.studies.machinery.files import StudyError, load_study
from mjgait.studies.machinery.runner import run_study

STUDY = SAFE_STUDY


@pytest.fixture(scope="module")
def ref(tmp_path_factory: pytest.TempPathFactory) -> dict:
    return finished_reference(tmp_path_factory.mktemp("ref"))


OTHER = STUDY.replace("step = 2.0", "step = 3.0")  # same name, another study


class _Killed(BaseException):
    """Stands for a kill -9 at this moment (nothing after it runs)."""


def _finished(tmp_path: Path, ref: dict) -> Path:
    """A folder holding a finished run of STUDY, with its figure and a file of the user's."""
    out = tmp_path / "o"
    out.mkdir()
    (out / "points.jsonl").write_bytes(b"\n".join(ref["lines"]) + b"\n")
    (out / "results.csv").write_bytes(ref["csv"])
    shutil.copy(ref["json"], out / "results.json")
    (out / "safe.png").write_bytes(b"png")
    (out / "notes.txt").write_text("mine")
    return out


def _header(out: Path) -> dict:
    return json.loads((out / "points.jsonl").read_bytes().split(b"\n")[0])


def test_killed_overwrite_never_leaves_a_journal_beside_other_results(tmp_path: Path, ref: dict,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    other = tmp_path / "other.toml"
    other.write_text(OTHER)
    new_st = load_study(other)
    old_hash = json.loads(ref["lines"][0])["study_hash"]
    real_replace = runner.os.replace
    for k in range(5):  # killed before the k-th move of the set-aside (4 files to move), or after them all
        d = tmp_path / f"k{k}"
        d.mkdir()
        out = _finished(d, ref)
        calls = [0]

        def replace(a, b, _k=k, _calls=calls):
            if _calls[0] == _k:
                raise _Killed
            _calls[0] += 1
            real_replace(a, b)

        monkeypatch.setattr(runner.os, "replace", replace)
        with pytest.raises(_Killed):
            if k == 4:  # every file moved: killed while solving the first point
                monkeypatch.setattr(runner, "solve_point", lambda task: (_ for _ in ()).throw(_Killed()))
            run_study(new_st, solver=SYN, out_dir=out, workers=1, progress=False, overwrite=True)
        monkeypatch.undo()
        results = [n for n in ("results.csv", "results.json", "safe.png") if (out / n).exists()]
        if (out / "points.jsonl").exists() and _header(out)["study_hash"] != old_hash:
            assert results == [], (k, results)  # a new journal stands alone
        else:
            assert (out / "points.jsonl").exists() or results == [], k  # old results only with their journal
        assert (out / "notes.txt").read_text() == "mine" and not (out / ".lock").exists()
        # the next run, with --overwrite, completes and leaves nothing of the old run
        oc = run_study(new_st, solver=SYN, out_dir=out, workers=1, progress=False, overwrite=True)
        assert _header(out)["study_hash"] != old_hash and oc.csv_path.read_bytes() != ref["csv"]
        assert sorted(p.name for p in out.iterdir()) == ["boundary.csv", "notes.txt", "points.jsonl", "results.csv",
                                                          "results.json"]


def test_results_without_their_journal_need_overwrite(tmp_path: Path, ref: dict,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    out = _finished(tmp_path, ref)
    (out / "points.jsonl").unlink()
    args = [str(ref["file"]), "--solver", SYN, "--out", str(out), "--workers", "1", "--no-progress"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--overwrite" in err and "results.json" in err, err
    assert (out / "results.csv").read_bytes() == ref["csv"]  # nothing touched
    assert main([*args, "--overwrite", "--no-plot"]) == 0  # no new figure: the old one must have gone
    assert (out / "results.csv").read_bytes() == ref["csv"] and not (out / "safe.png").exists()


def test_no_lock_file_after_a_sweep(tmp_path: Path, ref: dict) -> None:
    out = tmp_path / "o"
    run_study(load_study(ref["file"]), solver=SYN, out_dir=out, workers=1, progress=False)
    assert not (out / ".lock").exists()
    with pytest.raises(StudyError):  # refused (a journal is there): no lock file either
        run_study(load_study(ref["file"]), solver=SYN, out_dir=out, workers=1, progress=False)
    assert not (out / ".lock").exists()


def test_lock_of_a_deleted_lock_file_is_not_a_lock(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Between our open and our flock the sweep holding the folder ends and deletes .lock: the
    file we locked is no longer the folder's lock, so lock_folder locks the one there now."""
    import fcntl
    import os

    out = tmp_path / "o"
    out.mkdir()
    real = fcntl.flock
    first = [True]

    def flock(fd, op):
        if first[0]:
            first[0] = False
            os.unlink(out / ".lock")  # the other sweep's close: unlink, release
        return real(fd, op)

    monkeypatch.setattr(fcntl, "flock", flock)
    lock = runner.lock_folder(out)
    monkeypatch.undo()
    try:
        assert os.fstat(lock.fd).st_ino == os.stat(out / ".lock").st_ino
        with pytest.raises(StudyError, match="another sweep"):
            runner.lock_folder(out)
    finally:
        lock.close()
    assert not (out / ".lock").exists()
    runner.lock_folder(out).close()


def test_progress_bar_counts_what_the_summary_counts(tmp_path: Path, ref: dict,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    import tqdm

    bars = []

    class Spy(tqdm.tqdm):  # a bar that counts (a disabled bar does not) and writes nowhere
        def __init__(self, *a, **k):
            super().__init__(*a, **{**k, "file": io.StringIO()})
            bars.append(self)

    monkeypatch.setattr(tqdm, "tqdm", Spy)
    st = load_study(ref["file"])
    out = tmp_path / "o"
    oc = run_study(st, solver=SYN, out_dir=out, workers=1, progress=True)
    n_edge = sum(r["meta"]["role"] == "edge" for r in oc.records)
    assert n_edge > 0 and bars[-1].n == bars[-1].total == len(oc.records) == st.n_grid_points() + n_edge
    assert json.loads(oc.json_path.read_text())["n_points"] == len(oc.records)
    lines = (out / "points.jsonl").read_bytes().split(b"\n")[:20]
    shutil.rmtree(out)
    out.mkdir()
    (out / "points.jsonl").write_bytes(b"\n".join(lines) + b"\n")
    oc = run_study(st, solver=SYN, out_dir=out, workers=1, progress=True, resume=True)
    assert oc.n_resumed == 19 and bars[-1].n == bars[-1].total == len(oc.records)


# ---- the study listing -----------------------------------------------------------------------------

def test_listed_figure_is_the_figure_written(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``mjgait studies`` shows a study's figure label exactly when its figure file carries it."""
    from mjgait.studies.machinery import figures
    from mjgait.studies.machinery.catalog import shipped_studies

    written: list[str] = []
    monkeypatch.setattr(figures, "plot_contours", lambda rows, r, a, path, **k: written.append(Path(path).name))
    monkeypatch.setattr(figures, "plot_single_sweep", lambda rows, p, path, **k: written.append(Path(path).name))
    csv = tmp_path / "results.csv"
    csv.write_text("role,status\n")
    entries = shipped_studies()
    assert {e.name: e.figure for e in entries if e.figure} == {
        "crouch": "4", "pushoff": "6", "pushoff_x_crouch": "7", "hip": "8", "hip_x_crouch": "9"}
    for e in entries:
        st = load_study(e.path)
        if st.kind in ("sweep", "grid"):
            figures.plot_study(csv, st, out_dir=tmp_path)
            assert written[-1] == (f"fig{e.figure}_{e.name}.png" if e.figure else f"{e.name}.png")
        else:
            assert e.figure == ""  # swing and walk figures are named after the study alone


def test_resume_sets_aside_another_studys_results(tmp_path: Path, ref: dict, monkeypatch: pytest.MonkeyPatch) -> None:
    """A folder an older version's killed --overwrite left mixed: the journal of OTHER beside the
    results of STUDY. Resuming OTHER moves those results away before it solves anything; resuming
    STUDY itself keeps its own results; resuming a third study is refused and moves nothing."""
    other = tmp_path / "other.toml"
    other.write_text(OTHER)
    out = _finished(tmp_path, ref)
    d = tmp_path / "b"
    run_study(load_study(other), solver=SYN, out_dir=d, workers=1, progress=False)
    (out / "points.jsonl").write_bytes(b"\n".join((d / "points.jsonl").read_bytes().split(b"\n")[:6]) + b"\n")
    third = tmp_path / "third.toml"
    third.write_text(STUDY.replace("step = 2.0", "step = 5.0"))
    with pytest.raises(StudyError, match="another run"):
        run_study(load_study(third), solver=SYN, out_dir=out, workers=1, progress=False, resume=True)
    assert (out / "results.csv").read_bytes() == ref["csv"] and (out / "safe.png").exists()
    monkeypatch.setattr(runner, "solve_point", lambda task: (_ for _ in ()).throw(_Killed()))
    with pytest.raises(_Killed):
        run_study(load_study(other), solver=SYN, out_dir=out, workers=1, progress=False, resume=True)
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "points.jsonl"]
    # STUDY's own run, resumed from a shortened journal: its results stay until they are rewritten
    own = tmp_path / "c"
    own.mkdir()
    out2 = _finished(own, ref)
    (out2 / "points.jsonl").write_bytes(b"\n".join(ref["lines"][:10]) + b"\n")
    with pytest.raises(_Killed):  # solve_point still raises
        run_study(load_study(ref["file"]), solver=SYN, out_dir=out2, workers=1, progress=False, resume=True)
    assert (out2 / "results.csv").read_bytes() == ref["csv"] and (out2 / "safe.png").exists()
