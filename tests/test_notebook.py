"""The example notebook runs top to bottom, and the README's Python example as written.

Both on a PATH without a system ffmpeg: importing mjgait must make mediapy find the ffmpeg
that imageio-ffmpeg ships (a user's laptop often has none).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.slow


def _path_without_ffmpeg(tmp_path: Path) -> str:
    """PATH with every folder that holds an ffmpeg removed, plus this Python's folder."""
    keep = [d for d in os.environ.get("PATH", "").split(os.pathsep)
            if d and not (Path(d) / "ffmpeg").exists() and "mjgait-ffmpeg" not in d]
    return os.pathsep.join([str(Path(sys.executable).parent), *keep])


def test_notebook_executes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    pytest.importorskip("pandas")
    monkeypatch.setenv("PATH", _path_without_ffmpeg(tmp_path))
    monkeypatch.setenv("MUJOCO_GL", os.environ.get("MUJOCO_GL", "egl"))
    assert shutil.which("ffmpeg") is None or "mjgait-ffmpeg" in shutil.which("ffmpeg")
    nb = nbformat.read(ROOT / "examples" / "explore.ipynb", as_version=4)
    nbclient.NotebookClient(nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
                            ).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    text = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
    dkfs = [float(x) for x in re.findall(r"dKFS\s+([\d.]+) deg", text)]
    assert len(dkfs) == 2 and dkfs[0] > dkfs[1] + 20  # crouch takes away most swing knee flexion
    html = "".join(o.get("data", {}).get("text/html", "") for o in outputs)
    assert html.count("<video") >= 2  # both videos were encoded (ffmpeg found)
    # a clean read: no warnings on stderr (tqdm's about ipywidgets), no stray object reprs
    # (``<matplotlib.legend.Legend at 0x...>``), numbers as numbers (ΔKFS 1.1e-14 deg at crouch 28 shows as 0.00)
    stderr = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream" and o["name"] == "stderr")
    assert "Warning" not in stderr, stderr
    plain = [o["data"]["text/plain"] for o in outputs if o.get("output_type") == "execute_result"]
    assert not [t for t in plain if t.startswith("<")], plain
    (table,) = [t for t in plain if "delta_kfs_deg" in t]
    assert not re.search(r"\de[-+]\d", table), table
    row28 = next(line.split() for line in table.splitlines() if line.split()[1:2] == ["28.0"])
    assert row28[2] == "0.00", row28


def test_readme_python_example_runs_as_written(tmp_path: Path) -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = readme.split("## In Python or a notebook", 1)[1].split("```python", 1)[1].split("```", 1)[0]
    script = tmp_path / "example.py"
    script.write_text(block, encoding="utf-8")  # as written: show_video encodes with ffmpeg outside a notebook too
    env = dict(os.environ, PATH=_path_without_ffmpeg(tmp_path), MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    r = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "True" in r.stdout  # print(gait.stable, ...): the crouched MuJoCo gait is stable
