"""Output files appear whole or not at all: every writer goes through a temporary file beside the target."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mjgait.infra.outputs import atomic_path


def test_atomic_path_renames_on_success_and_cleans_up_on_error(tmp_path: Path) -> None:
    target = tmp_path / "sub" / "fig.png"
    with atomic_path(target) as tmp:
        assert tmp.suffix == ".png" and tmp.parent == target.parent and tmp != target
        tmp.write_bytes(b"ok")
    assert target.read_bytes() == b"ok"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("writer died")
    assert target.read_bytes() == b"ok"  # the old file is untouched
    assert sorted(p.name for p in target.parent.iterdir()) == ["fig.png"]  # no temporary left


def test_interrupted_video_leaves_no_broken_file(tmp_path: Path, synthetic_gait, monkeypatch) -> None:
    from mjgait.viz import render

    def frames_then_fail(*a, **k):
        yield np.zeros((64, 96, 3), np.uint8)
        raise KeyboardInterrupt

    monkeypatch.setattr(render, "iter_frames", frames_then_fail)
    out = tmp_path / "walk.mp4"
    with pytest.raises(KeyboardInterrupt):
        render.render_video(out, synthetic_gait(), steps=1, fps=8, size=(96, 64), renderer="stick", progress=False)
    assert list(tmp_path.iterdir()) == []


def test_failed_export_leaves_no_file(tmp_path: Path, synthetic_gait, monkeypatch) -> None:
    from mjgait.viz import export

    def broken(name):  # fails while the file is being written
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(export, "csv_header", broken)
    with pytest.raises(OSError):
        export.export_cycle(synthetic_gait(), tmp_path / "cycle.csv")
    assert list(tmp_path.iterdir()) == []
