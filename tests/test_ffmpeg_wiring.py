"""Without a system ffmpeg, mediapy must run imageio-ffmpeg's binary by its full path: importing
mjgait leaves PATH alone, and an ``ffmpeg`` planted where the old wiring looked (a predictable
folder under the temporary directory) or anywhere else off PATH never runs."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mediapy")
imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")

SCRIPT = """
import os, sys
path_before = os.environ["PATH"]
import mjgait
assert os.environ["PATH"] == path_before, "import mjgait changed PATH"
import mediapy, numpy as np
frames = np.zeros((4, 16, 16, 3), np.uint8)
mediapy.write_video(sys.argv[1], frames, fps=10)
print("ffmpeg:", mediapy._config.ffmpeg_name_or_path)
"""


def _plant(folder: Path, marker: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    fake = folder / "ffmpeg"
    fake.write_text(f"#!/bin/sh\necho ran > {marker}\nexit 1\n")
    fake.chmod(0o755)


@pytest.mark.parametrize("mediapy_first", [False, True])
def test_planted_ffmpeg_never_runs(tmp_path: Path, mediapy_first: bool) -> None:
    marker = tmp_path / "planted-ran"
    tmpdir = tmp_path / "tmp"
    exe = imageio_ffmpeg.get_ffmpeg_exe()
    tag = hashlib.sha1(exe.encode()).hexdigest()[:12]
    _plant(tmpdir / f"mjgait-ffmpeg-{os.getuid()}-{tag}", marker)  # where the old wiring looked
    _plant(tmp_path / "cwd", marker)  # the working folder: never searched either
    keep = [d for d in os.environ.get("PATH", "").split(os.pathsep) if d and not (Path(d) / "ffmpeg").exists()]
    env = dict(os.environ, PATH=os.pathsep.join([str(Path(sys.executable).parent), *keep]), TMPDIR=str(tmpdir),
               MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    script = SCRIPT if not mediapy_first else SCRIPT.replace("import mjgait\n", "import mediapy\nimport mjgait\n", 1)
    video = tmp_path / "v.mp4"
    r = subprocess.run([sys.executable, "-c", script, str(video)], cwd=tmp_path / "cwd", env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert not marker.exists(), "a planted ffmpeg ran"
    assert video.stat().st_size > 0
    assert f"ffmpeg: {exe}" in r.stdout  # mediapy runs the bundled binary by its full path
