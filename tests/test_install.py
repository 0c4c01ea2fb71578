"""The package as a user installs it: a wheel in a fresh virtual environment, run from another folder.

The wheel is built from a copy of the sources (so no build folder of this checkout can
leak into it) without build isolation (no network needed); the fresh environment sees
the dependencies already installed here through a ``.pth`` line, so nothing is
downloaded, but mjgait itself comes only from the wheel.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "LICENSE", "mjgait", "models", "sweeps")

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("install")
    src = tmp / "src"
    src.mkdir()
    for name in SOURCES:
        p = ROOT / name
        if p.is_dir():
            shutil.copytree(p, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
        else:
            shutil.copy2(p, src / name)
    dist = tmp / "dist"
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                        "-w", str(dist), str(src)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    wheel = next(dist.glob("mjgait-*.whl"))
    env = tmp / "env"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env)], check=True)
    site = next((env / "lib").glob("python*/site-packages"))
    # the dependencies from this environment; mjgait from the wheel only
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site),
                        str(wheel)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    work = tmp / "elsewhere"
    work.mkdir()
    run_env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    run_env["NUMBA_CACHE_DIR"] = str(tmp / "numba_cache")
    run_env.setdefault("MUJOCO_GL", "egl")
    return {"python": str(env / "bin" / "python"), "cwd": str(work), "env": run_env, "site": site}


def _mjgait(inst: dict, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([inst["python"], "-m", "mjgait", *args], cwd=inst["cwd"], env=inst["env"],
                          capture_output=True, text=True, timeout=timeout)


def test_wheel_carries_the_data_and_imports_from_itself(installed) -> None:
    r = subprocess.run([installed["python"], "-c", "import mjgait, mjgait.resources as r; "
                        "print(mjgait.__file__); print(r.models_dir()); print(r.sweeps_dir())"],
                       cwd=installed["cwd"], env=installed["env"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    where, models, sweeps = r.stdout.split()
    assert where.startswith(str(installed["site"])), where  # not this checkout
    assert Path(models, "scene.xml").is_file() and Path(sweeps, "crouch.toml").is_file()
    assert str(ROOT) not in models and str(ROOT) not in sweeps


def test_version_and_study_list(installed) -> None:
    from mjgait import __version__

    r = _mjgait(installed, "--version")
    assert r.returncode == 0 and r.stdout.strip() == f"mjgait {__version__}"
    r = _mjgait(installed, "studies")
    assert r.returncode == 0, r.stderr
    names = {line.split()[0] for line in r.stdout.splitlines()[1:]}
    assert {"crouch", "pushoff", "hip", "pushoff_x_crouch", "hip_x_crouch"} <= names


def test_mujoco_gait_from_the_wheel(installed) -> None:
    from mjgait import WalkerParams, find_gait

    r = _mjgait(installed, "run", "--engine", "mujoco", "--crouch", "22.5", "--json", "-")
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout)
    ref = find_gait(WalkerParams(crouch_deg=22.5), engine="analytic").measures["delta_kfs_deg"]
    # the engines agree on dKFS within 0.05 deg over the whole region (tests/test_cross_engine.py)
    assert out["engine"] == "mujoco" and out["periodic"] is True
    assert abs(out["delta_kfs_deg"] - ref) < 0.05, (out["delta_kfs_deg"], ref)


def test_sweep_by_name_from_the_wheel(installed, tmp_path) -> None:
    out_dir = tmp_path / "crouch"
    r = _mjgait(installed, "sweep", "crouch", "--engine", "analytic", "--out", str(out_dir), "--no-progress")
    assert r.returncode == 0, r.stderr[-2000:]
    rows = (out_dir / "results.csv").read_text().splitlines()
    assert len(rows) > 20 and any(",ok," in row for row in rows)
