"""The explorer as a long-running service: it heals dead workers, answers every error as JSON,
drops abandoned jobs, cleans up its workers when it is stopped or killed, and its downloads.

One server (a background thread, a free loopback port, one worker process) serves the tests
of the module; the shutdown tests start their own in a subprocess. Only 127.0.0.1 is used.
"""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("starlette", reason="the explorer's server needs starlette (pip install 'mjgait[explore]')")
pytest.importorskip("uvicorn", reason="the explorer's server needs uvicorn (pip install 'mjgait[explore]')")

from mjgait import WalkerParams, find_gait  # noqa: E402
from mjgait.explore.latency import get_json  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
#: a worker warms up (compiled analytic code, the MuJoCo model) in 2-15 s, longer on a loaded machine
READY_S = 45.0
#: the module's server starting: the first start after the compiled code changed compiles it (minutes)
FIRST_READY_S = 300.0


@pytest.fixture(scope="module")
def served():
    from mjgait.explore.server import ExplorerState, start_in_thread

    state = ExplorerState(workers=1)
    server, th, url = start_in_thread(state=state)
    assert state.pool.wait_ready(FIRST_READY_S)
    yield url, state
    server.should_exit = True
    th.join(timeout=15)
    state.close()


def _get(url: str, timeout_s: float = 60.0) -> tuple[int, bytes, dict]:
    try:
        with urllib.request.urlopen(url, timeout=timeout_s) as r:
            return r.status, r.read(), dict(r.headers)
    except urllib.error.HTTPError as e:
        return e.code, e.read(), dict(e.headers)


def _kill_worker(state) -> int:
    (pid,) = state.pool.pids()
    os.kill(pid, signal.SIGKILL)
    return pid


def test_a_dead_worker_heals_gait_compare_and_edge(served):
    url, state = served
    old = _kill_worker(state)
    time.sleep(0.2)
    for path in ("/api/gait?crouch=2&engine=mujoco", "/api/compare?crouch=2.5", "/api/edge?pushoff=5&hip_k=0"):
        status, body = get_json(url + path, timeout_s=2 * READY_S)
        assert status == 200, (path, body)
    assert state.pool.pids() != [old] and state.pool.stats()["respawns"] >= 1
    assert body["edge_deg"] is None and body["status"]  # push-off 5 N s: no gait even at crouch 0
    # a worker killed while it runs the job: the job is retried on its replacement
    assert state.pool.wait_ready(READY_S)
    import threading

    out = {}
    th = threading.Thread(target=lambda: out.update(r=get_json(url + "/api/gait?crouch=3&engine=mujoco",
                                                               timeout_s=2 * READY_S)))
    th.start()
    t0 = time.monotonic()
    while state.pool.stats()["running"] == 0 and time.monotonic() - t0 < 10:
        time.sleep(0.02)
    _kill_worker(state)
    th.join(timeout=2 * READY_S)
    assert out["r"][0] == 200 and out["r"][1]["engine"] == "mujoco"


@pytest.mark.parametrize("path, status", [
    ("/api/nothing", 404), ("/static/nothing.js", 404), ("/api/gait?crouch=abc", 400),
    ("/api/compare?crouch=70", 400), ("/api/compare?engine=analytic", 400), ("/api/edge?crouch=3", 400),
    ("/api/edge?pushoff=-1", 400), ("/api/download/cycle.xls", 404), ("/api/download/cycle.csv?crouch=45", 422),
    ("/api/download/gait.mp4?renderer=opengl", 400), ("/api/download/cycle.csv?renderer=stick", 400),
])
def test_every_error_is_json_with_a_status_that_says_whose_fault(served, path, status):
    url, _ = served
    code, body, headers = _get(url + path)
    assert code == status, body
    assert headers["content-type"].startswith("application/json")
    msg = json.loads(body)
    assert set(msg) == {"error"} and msg["error"] and "\n" not in msg["error"]


def test_a_job_past_its_time_is_504_json(served):
    url, state = served
    state.pool.timeout_s = 0.05
    try:
        status, body = get_json(url + "/api/edge?pushoff=37&hip_k=0.5", timeout_s=30)
    finally:
        state.pool.timeout_s = 60.0
    assert status == 504 and "longer than 0.05 s" in body["error"]
    assert state.pool.wait_ready(READY_S)  # its worker was replaced


def test_abandoned_edges_do_not_hold_up_a_gait(served):
    """Clients that ask for a crouch edge and hang up: their jobs are dropped (queued) or stopped
    (running), so a MuJoCo gait asked for next waits for none of them."""
    url, state = served
    assert state.pool.wait_ready(READY_S)
    port = int(url.rsplit(":", 1)[1])
    for i in range(12):
        s = socket.create_connection(("127.0.0.1", port))
        s.sendall(f"GET /api/edge?pushoff={31 + i / 2:g}&hip_k=0 HTTP/1.1\r\nHost: x\r\n\r\n".encode())
        time.sleep(0.05)
        s.close()
    t0 = time.monotonic()
    while (state.pool.stats()["queued"] or state.pool.stats()["running"]) and time.monotonic() - t0 < 10:
        time.sleep(0.05)
    # the running edge stops before its next solve (< 1 s), the queued ones never run
    assert state.pool.stats()["queued"] == 0 and state.pool.stats()["running"] == 0
    t0 = time.monotonic()
    status, body = get_json(url + "/api/gait?crouch=4&engine=mujoco", timeout_s=120)
    took = time.monotonic() - t0
    assert status == 200 and body["periodic"]
    # a MuJoCo gait takes 0.5-5 s (5 on a loaded 2-core machine); the 12 edges, 5-15 s each in
    # one worker, would have taken a minute or more
    assert took < 20, took


def test_a_cache_hit_says_cached(served):
    url, _ = served
    a = get_json(url + "/api/gait?crouch=6.5")[1]
    b = get_json(url + "/api/gait?crouch=6.5")[1]
    assert a["cached"] is False and b["cached"] is True
    assert {k: v for k, v in a.items() if k != "cached"} == {k: v for k, v in b.items() if k != "cached"}
    m1, m2 = (get_json(url + "/api/gait?crouch=6.5&engine=mujoco", timeout_s=120)[1] for _ in range(2))
    assert m2["cached"] is True and m1["delta_kfs_deg"] == m2["delta_kfs_deg"]


def test_meta_serves_the_status_words_and_the_video_colours(served):
    from mjgait.explore.words import STATUS_WORDS
    from mjgait.viz.playback import STANCE_RGBA, SWING_RGBA
    from mjgait.walker.results import Status

    url, _ = served
    meta = get_json(url + "/api/meta")[1]
    assert meta["status_words"] == STATUS_WORDS and set(STATUS_WORDS) == {s.value for s in Status}
    assert all(w and w != k for k, w in STATUS_WORDS.items())
    for role, rgba in (("stance", STANCE_RGBA), ("swing", SWING_RGBA)):
        rgb = [int(meta["colours"][role][i:i + 2], 16) / 255 for i in (1, 3, 5)]
        assert rgb == pytest.approx(rgba[:3], abs=0.5 / 255), role  # the same colour, to the hex digit
    failed = get_json(url + "/api/gait?crouch=45")[1]
    assert failed["words"] == STATUS_WORDS[failed["status"]]
    assert sorted(s["max"] for s in meta["sliders"]) == [59.5, 100.0, 400.0]  # WalkerParams' whole ranges


def test_explorer_and_cli_agree_on_a_failed_point():
    """Crouch 40 deg at 40 N s has no gait: the explorer reaching it from crouch 28 (where a warm
    start used to end in invalid_state) says what the CLI says (continued from the nominal gait)."""
    from mjgait.explore.service import AnalyticService

    cli = find_gait(WalkerParams(crouch_deg=40.0))
    for path in ([28.0, 40.0], [22.5, 45.0, 40.0], [40.0]):
        svc = AnalyticService()
        for c in path:
            g = svc.gait(WalkerParams(crouch_deg=c))
        assert not g.periodic
        assert (g.status, g.reason) == (cli.status, cli.reason), path


def test_downloads_are_the_package_writers_files(served, tmp_path):
    from mjgait.viz.export import cycle_table, read_mot

    url, _ = served
    q = "crouch=12&pushoff=40&hip_k=0"
    status, data, headers = _get(f"{url}/api/download/cycle.csv?{q}")
    assert status == 200 and 'filename="mjgait_crouch12_pushoff40_hipk0_cycle.csv"' in headers["content-disposition"]
    rows = list(csv.reader(io.StringIO(data.decode())))
    ref = cycle_table(find_gait(WalkerParams(crouch_deg=12.0)))
    assert len(rows) == 102 and len(rows[0]) == len(ref)
    knee = np.array([float(r[rows[0].index("knee_angle_r_deg")]) for r in rows[1:]])
    # the server's gait is warm-started, the reference continued from the nominal gait: the same
    # fixed point to ~1e-9 (test_explore.py); the CSV prints 8 significant digits
    assert knee == pytest.approx(ref["knee_angle_r"], abs=1e-5)
    status, data, _ = _get(f"{url}/api/download/cycle.mot?{q}")
    (tmp_path / "c.mot").write_bytes(data)
    header, names, table = read_mot(tmp_path / "c.mot")
    assert status == 200 and header["inDegrees"] == "yes" and table.shape == (101, len(names))
    status, data, _ = _get(f"{url}/api/download/walker.osim?{q}")
    root = ET.fromstring(data)
    coords = {c.get("name") for c in root.iter("Coordinate")}
    assert status == 200 and {"knee_angle_r", "hip_flexion_l", "pelvis_tx"} <= coords <= set(names)


def test_video_download_is_one_short_gait_cycle(served, tmp_path):
    import imageio_ffmpeg

    from mjgait.explore.downloads import VIDEO
    from mjgait.viz.playback import n_frames

    url, _ = served
    t0 = time.monotonic()
    status, data, headers = _get(f"{url}/api/download/gait.mp4?crouch=10&renderer=stick", timeout_s=120)
    took = time.monotonic() - t0
    assert status == 200 and headers["content-type"] == "video/mp4", data[:200]
    (tmp_path / "g.mp4").write_bytes(data)
    gen = imageio_ffmpeg.read_frames(str(tmp_path / "g.mp4"))
    meta = next(gen)
    n = sum(1 for _ in gen)
    g = find_gait(WalkerParams(crouch_deg=10.0))
    assert tuple(meta["size"]) == VIDEO["size"]
    assert n == n_frames(g, steps=VIDEO["steps"], fps=VIDEO["fps"], speed=1.0)
    # about 30 frames: a few seconds in a worker, 30 s on a loaded machine at most
    assert took < 30, took


# --- stopping the server --------------------------------------------------------------------


def _descendants(pid: int) -> set[int]:
    """Pids of every live process below ``pid`` (from /proc)."""
    kids: dict[int, list[int]] = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = open(f"/proc/{d}/stat").read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if stat[0] != "Z":
                kids.setdefault(int(stat[1]), []).append(int(d))
    out, todo = set(), [pid]
    while todo:
        for c in kids.get(todo.pop(), []):
            out.add(c)
            todo.append(c)
    return out


def _alive(pid: int) -> bool:
    try:
        return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_no_worker_outlives_the_server(sig):
    """``python -m mjgait.explore`` started, its workers spawned, then SIGTERM (uvicorn's shutdown,
    which used to leave the workers running) or SIGKILL (no shutdown at all: each worker's
    PR_SET_PDEATHSIG, or its parent-pid watchdog): no process of the server survives it."""
    p = subprocess.Popen([sys.executable, "-m", "mjgait.explore", "--host", "127.0.0.1", "--port", "0",
                          "--no-browser"], cwd=REPO, env=dict(os.environ, PYTHONPATH=str(REPO)),
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    procs: set[int] = set()
    try:
        line = p.stderr.readline()
        assert "http://127.0.0.1:" in line, line
        url = line.split()[3].rstrip("/")
        t0 = time.monotonic()
        workers: list[int] = []
        while len(workers) < 2 and time.monotonic() - t0 < 30:
            try:  # the port is bound before the server listens on it
                workers = [w["pid"] for w in get_json(url + "/api/health", timeout_s=10)[1]["workers"]]
            except urllib.error.URLError:
                pass
            time.sleep(0.2)
        time.sleep(2.0)  # the workers are past their start-up, into the warm-up
        procs = _descendants(p.pid)
        assert set(workers) <= procs and len(workers) == 2, (workers, procs)
        p.send_signal(sig)
        p.wait(timeout=20)
        t0 = time.monotonic()
        while any(_alive(q) for q in procs) and time.monotonic() - t0 < 15:
            time.sleep(0.1)
        left = [q for q in procs if _alive(q)]
        assert not left, f"still running after {sig.name}: {left}"
    finally:
        if p.poll() is None:
            p.kill()
        for q in procs:
            if _alive(q):
                os.kill(q, signal.SIGKILL)
