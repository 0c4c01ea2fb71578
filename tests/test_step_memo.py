"""A sweep's shared step maps (engines/mujoco/memo.py): a map from the memo is the computed one."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
from sweep_doubles import SYN

from mjgait.engines.mujoco.engine import MujocoEngine
from mjgait.studies.machinery import points, runner
from mjgait.studies.machinery.files import parse_study
from mjgait.walker.params import WalkerParams

V = np.array([0.35808861, -1.45058503, -0.82325462])


def _fields(r) -> dict:
    return {f.name: getattr(r, f.name) for f in dataclasses.fields(r)}


def _assert_same(a, b) -> None:
    fa, fb = _fields(a), _fields(b)
    assert fa.keys() == fb.keys()
    for k in fa:
        x, y = fa[k], fb[k]
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=k)
        elif k == "extra":
            assert x.keys() == y.keys()
            for e in x:
                if isinstance(x[e], np.ndarray):
                    np.testing.assert_array_equal(x[e], y[e], err_msg=e)
                else:
                    assert repr(x[e]) == repr(y[e]), e
        else:
            assert repr(x) == repr(y), k


def test_memo_returns_the_computed_step(tmp_path):
    p, q = WalkerParams(), WalkerParams(crouch_deg=1.0)
    plain = MujocoEngine(threads=1)
    eng = MujocoEngine(threads=1)
    with eng.share_step_maps(str(tmp_path)):
        first = eng.step(V, p, record=False)     # computed (recorded) and stored
        rec = eng.step(V, p, record=True)        # from the entry, with its trajectory
        unrec = eng.step(V, p, record=False)     # from the entry, without it
        other = eng.step(V, q, record=True)      # another input: computed
        assert (eng.memo.hits, eng.memo.misses) == (2, 2)
        eng.memo.max_bytes = 0                   # full: the next entries hold no trajectory
        small = eng.step(V, p.replace(crouch_deg=2.0), record=True)
        assert eng.step(V, p.replace(crouch_deg=2.0), record=True).t.size == small.t.size  # computed again
        assert eng.step(V, p.replace(crouch_deg=2.0), record=False).t.size == 0           # from the entry
        assert (eng.memo.hits, eng.memo.misses) == (3, 4)
    assert eng.memo is None and len(list(tmp_path.glob("*.pkl"))) == 3
    assert rec.t.size > 100 and first.t.size == 0 and unrec.t.size == 0
    _assert_same(first, plain.step(V, p, record=False))
    _assert_same(unrec, first)
    _assert_same(rec, plain.step(V, p, record=True))
    _assert_same(other, plain.step(V, q, record=True))
    _assert_same(small, plain.step(V, p.replace(crouch_deg=2.0), record=True))


def test_step_options_are_part_of_the_key(tmp_path):
    p = WalkerParams()
    eng = MujocoEngine(threads=1)
    with eng.share_step_maps(str(tmp_path)):
        a = eng.step(V, p, record=False)
        b = eng.step(V, p, record=False, pushoff_angle_rad=0.3)
        assert eng.memo.hits == 0
    assert not np.array_equal(a.v_end, b.v_end)


def test_no_memo_without_its_folder(tmp_path):
    eng = MujocoEngine(threads=1)
    with eng.share_step_maps(str(tmp_path / "elsewhere")):  # e.g. a sweep's folder on another machine
        assert eng.memo is None
        assert eng.step(V, WalkerParams(), record=False).ok


def test_sweep_points_get_a_memo_folder_for_the_run_only(tmp_path, monkeypatch):
    seen = []

    def spy(engine, folder):
        seen.append(folder)
        assert folder and os.path.isdir(folder)
        return points.contextlib.nullcontext()

    monkeypatch.setattr(runner, "shares_step_maps", lambda engine: True)
    monkeypatch.setattr(points, "shared_step_maps", spy)
    study = parse_study({"study": {"name": "memo", "kind": "sweep"}, "base": {},
                             "axis": {"param": "crouch_deg", "start": 0.0, "min": 0.0, "max": 2.0, "step": 1.0}})
    runner.run_study(study, engine="synthetic", out_dir=tmp_path / "out", workers=1, solver=SYN, progress=False)
    assert len(seen) >= 3 and len(set(seen)) == 1
    assert not os.path.exists(seen[0])


def _memo_in_child(tmp: str) -> str:
    """The memo folder of a process that then dies without cleaning up (as under kill -9)."""
    import subprocess
    import sys

    code = ("import os, sys, tempfile; tempfile.tempdir = sys.argv[1]; "
            "from mjgait.engines.mujoco.memo import new_memo_folder; print(new_memo_folder(), flush=True); os._exit(9)")
    r = subprocess.run([sys.executable, "-c", code, tmp], capture_output=True, text=True)
    assert r.returncode == 9, r.stderr
    return r.stdout.strip()


def test_stale_memo_folders_are_removed_and_no_others(tmp_path, monkeypatch):
    import time

    from mjgait.engines.mujoco import memo

    monkeypatch.setattr(memo.tempfile, "tempdir", str(tmp_path))
    dead = _memo_in_child(str(tmp_path))                   # its owner is gone: removed
    alive = memo.new_memo_folder()                         # this process's: kept
    reused = memo.new_memo_folder()                        # this PID, another start time: a reused PID
    with open(os.path.join(reused, "owner"), "w") as fh:
        fh.write(f"{os.getpid()} 1\n")
    old = tmp_path / "mjgait-steps-old"                    # no owner file (an older version), 2 h old
    old.mkdir()
    os.utime(old, (time.time() - 7200, time.time() - 7200))
    young = tmp_path / "mjgait-steps-young"                # no owner file, fresh: kept
    young.mkdir()
    target = tmp_path / "target"                           # a link to a folder whose owner is gone: not followed
    target.mkdir()
    (target / "owner").write_text("999999999 1\n")
    (tmp_path / "mjgait-steps-link").symlink_to(target)
    (tmp_path / "mjgait-steps-file").write_text("x")       # not a folder
    others = []
    if os.getuid() == 0:                                   # another user's folder, owner gone: never touched
        other = tmp_path / "mjgait-steps-other"
        other.mkdir()
        (other / "owner").write_text("999999999 1\n")
        os.chown(other, 54321, 54321)
        others.append(other)
    assert os.path.isdir(dead) and os.path.isfile(os.path.join(dead, "owner"))
    removed = memo.remove_stale_memo_folders()
    expected = [dead, str(old)] + ([reused] if memo._start_time(os.getpid()) else [])
    assert sorted(removed) == sorted(expected)
    assert not os.path.exists(dead) and not old.exists() and os.path.isdir(alive) and young.is_dir()
    assert (target / "owner").exists() and (tmp_path / "mjgait-steps-link").is_symlink()
    assert (tmp_path / "mjgait-steps-file").is_file() and all(o.is_dir() for o in others)


def test_a_killed_sweeps_memo_folder_goes_at_the_next_sweep(tmp_path, monkeypatch):
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    tmp = tmp_path / "tmp"
    tmp.mkdir()
    repo = Path(__file__).resolve().parent.parent
    code = f"""
import sys, tempfile
tempfile.tempdir = {str(tmp)!r}
from mjgait.studies.machinery import runner
from mjgait.studies.machinery.files import parse_study
runner.shares_step_maps = lambda engine: True   # a MuJoCo sweep's memo folder
st = parse_study({{"study": {{"name": "k", "kind": "sweep"}},
                  "axis": {{"param": "crouch_deg", "start": 0.0, "min": 0.0, "max": 20.0, "step": 1.0}}}})
runner.run_study(st, engine="synthetic", out_dir={str(tmp_path / "o1")!r}, workers=1, solver={SYN!r}, progress=False)
"""
    env = dict(os.environ, MJGAIT_SYNTHETIC_DELAY_S="0.2",
               PYTHONPATH=os.pathsep.join([str(repo / "tests"), str(repo), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60 and not any(f.stat().st_size for f in tmp.glob("mjgait-steps-*/owner")):
        time.sleep(0.05)  # the folder and its owner file written: the sweep is running
    left = list(tmp.glob("mjgait-steps-*"))
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    assert len(left) == 1 and left[0].is_dir()  # the killed sweep could not delete it
    monkeypatch.setattr(runner.tempfile, "tempdir", str(tmp))
    study = parse_study({"study": {"name": "next", "kind": "sweep"}, "base": {},
                         "axis": {"param": "crouch_deg", "start": 0.0, "min": 0.0, "max": 2.0, "step": 1.0}})
    runner.run_study(study, engine="analytic", out_dir=tmp_path / "o2", workers=1, solver=SYN, progress=False)
    assert list(tmp.glob("mjgait-steps-*")) == []
