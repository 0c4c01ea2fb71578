"""The analytic right-hand side's mode-specialised copies against its general one and its sparse sums against
the dense ones (bit for bit), the parallel
precompile step's parts and the fresh-clone demo benchmark's plumbing."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from mjgait.engines.analytic.dynamics import (
    CONTACT_ARC,
    CONTACT_HELD,
    CONTACT_NONE,
    CONTACT_TOE,
    compiled_model,
    gauss_solve,
    rhs_into,
    rhs_into_general,
)
from mjgait.gait.continuation import find_gait
from mjgait.walker.geometry import model_arrays
from mjgait.walker.params import WalkerParams


@pytest.mark.parametrize("params", [WalkerParams(), WalkerParams(crouch_deg=10.0), WalkerParams(pushoff_Ns=60.0),
                                    WalkerParams(knee_const_Nm=0.5, knee_k_Nm_per_rad=0.1)])
def test_specialised_rhs_equals_general_bit_for_bit(params):
    """Along a recorded gait (every contact and knee mode at every recorded state, with and without joint
    torques) the specialised right-hand side equals the general one exactly: they run the same operations
    in the same order, only with the matrix sizes known when compiling, so no tolerance is allowed."""
    g = find_gait(params.replace(knee_const_Nm=0.0, knee_k_Nm_per_rad=0.0))
    assert g.periodic, g.reason
    model = compiled_model(model_arrays(params))
    q, qd = g.step.q, g.step.qd
    assert q.shape[0] > 20
    n = 0
    for i in range(0, q.shape[0], max(1, q.shape[0] // 40)):
        for contact in (CONTACT_ARC, CONTACT_TOE, CONTACT_NONE, CONTACT_HELD):
            for locked in (False, True):
                model.clock[0] = 0.05 * i  # the torques' time (a window's inside and outside)
                rhs_into(q[i], qd[i], model, contact, locked, 0.01)
                fast = model.work[132:143].copy()
                rhs_into_general(q[i], qd[i], model, contact, locked, 0.01)
                ref = model.work[132:143].copy()
                # entries a mode leaves unset (NaN in both) compare equal; every value bit for bit
                assert np.array_equal(fast, ref, equal_nan=True), (i, contact, locked, fast - ref)
                n += 1
    assert n > 100


@pytest.mark.parametrize("params", [WalkerParams(), WalkerParams(crouch_deg=15.0, hip_k_Nm_per_rad=2.0),
                                    WalkerParams(slope_deg=3.0),
                                    WalkerParams(knee_const_Nm=0.5, knee_k_Nm_per_rad=0.1)])
def test_state_form_rhs_equals_rhs_into_bit_for_bit(params):
    """The integrator's stages take the right-hand side in its state form (the walker's numbers as one flat
    array, the velocities read from the state at offset 6): the same numbers and operations as
    ``rhs_into`` on the tuple and the sliced state, so equal bit for bit, in every contact and knee mode,
    on level ground and a slope, with the hip spring and with joint torques (their form on the tuple)."""
    from mjgait.engines.analytic.dynamics import rhs_state_into, rhs_state_torques_into

    g = find_gait(WalkerParams())
    assert g.periodic, g.reason
    model = compiled_model(model_arrays(params))
    fl = model.flat
    # the flat copy holds the tuple's numbers
    assert np.array_equal(fl[0:42], model.body_a.ravel()) and np.array_equal(fl[42:84], model.body_b.ravel())
    assert np.array_equal(fl[84:91], model.body_m) and np.array_equal(fl[98:105], model.body_ang)
    q, qd = g.step.q, g.step.qd
    n = 0
    for i in range(0, q.shape[0], max(1, q.shape[0] // 20)):
        y = np.concatenate([q[i], qd[i]])
        for contact in (CONTACT_ARC, CONTACT_TOE, CONTACT_NONE, CONTACT_HELD):
            for locked in (False, True):
                model.clock[0] = 0.05 * i
                rhs_into(q[i], qd[i], model, contact, locked, 0.01)
                ref = model.work[132:144].copy()
                rhs_state_torques_into(y, model, contact, locked)
                assert np.array_equal(model.work[132:144], ref, equal_nan=True), (i, contact, locked)
                if not model.torque_on:
                    rhs_state_into(y, fl, model.work, contact, locked)
                    assert np.array_equal(model.work[132:140], ref[:8], equal_nan=True), (i, contact, locked)
                    assert np.array_equal(model.work[143:144], ref[11:12], equal_nan=True)
                n += 1
    assert n > 100


def _dense_sums(work, nu):
    """The reduced solve's products M G, G^T M G and G^T (f - M w) from ``work`` (its M, f, G and w) with
    every term of every sum, zeros included, in the order of the sums: plain Python floats, the same IEEE
    operations as the compiled code without its skipping of G's zeros."""
    M = [[work[6 * r + k] for k in range(6)] for r in range(6)]
    G = [[work[66 + k * nu + c] for c in range(nu)] for k in range(6)]
    fk = [work[36 + k] - M[k][0] * work[90] - M[k][1] * work[91] for k in range(6)]
    MG = []
    for r in range(6):
        row = []
        for c in range(nu):
            acc = 0.0
            for k in range(6):
                acc += M[r][k] * G[k][c]
            row.append(acc)
        MG.append(row)
    A, b = [[0.0] * nu for _ in range(nu)], [0.0] * nu
    for c in range(nu):
        for r in range(nu):
            acc = 0.0
            for k in range(6):
                acc += G[k][r] * MG[k][c]
            A[r][c] = acc
        acc = 0.0
        for k in range(6):
            acc += G[k][c] * fk[k]
        b[c] = acc
    return np.array(MG).ravel(), np.array(A), np.array(b)


@pytest.mark.parametrize("locked", [False, True])
def test_reduced_solve_skips_only_exact_zeros(locked):
    """With the swing knee free the compiled solve leaves out the products with a zero entry of the
    null-space basis G (most of G: its angle rows pick one coordinate each). A product with an exact zero
    adds exactly zero to a sum, so the matrices it forms must equal the dense sums (every term, in order)
    bit for bit: no tolerance. Checked at states along the nominal gait, where G's rows of the contact
    Jacobian are non-zero."""
    p = WalkerParams()
    g = find_gait(p)
    assert g.periodic, g.reason
    model = compiled_model(model_arrays(p))
    nu = 2 if locked else 3
    q, qd = g.step.q, g.step.qd
    zeros = 0
    for i in range(0, q.shape[0], max(1, q.shape[0] // 25)):
        rhs_into(q[i], qd[i], model, CONTACT_ARC, locked, 0.01)
        w = model.work
        zeros += int(np.sum(w[66:66 + 6 * nu] == 0.0))
        mg, a, b = _dense_sums(w, nu)
        assert mg.tobytes() == w[96:96 + 6 * nu].tobytes(), (i, mg - w[96:96 + 6 * nu])
        # G^T M G and its right-hand side are solved in place: compare what they give, the accelerations
        udd = gauss_solve(a, b)
        qdd = np.empty(6)
        for r in range(6):
            acc = w[90 + r]
            for c in range(nu):
                acc += w[66 + r * nu + c] * udd[c]
            qdd[r] = acc
        assert qdd.tobytes() == w[132:138].tobytes(), (i, qdd - w[132:138])
    assert zeros > 0  # there were zeros to skip


@pytest.mark.skipif(shutil.which("git") is None or shutil.which("make") is None, reason="needs git and make")
def test_demo_fresh_bench_runs_make_demo_in_a_clone(tmp_path):
    """demo_fresh_s times ``make demo`` in a clone: a repository whose demo writes a file gives exit code 0
    and a time, and the file is written in the clone, not in the repository itself."""
    from mjgait.cli.bench import bench_demo_fresh

    repo = tmp_path / "repo"
    repo.mkdir()
    (repo / "Makefile").write_text("demo:\n\techo ran > demo_marker\n")
    for cmd in (["init", "-q"], ["add", "Makefile"],
                ["-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "demo"]):
        subprocess.run(["git", *cmd], cwd=repo, check=True)
    out = bench_demo_fresh(repo)
    assert out["demo_fresh_exit_code"] == 0
    assert out["demo_fresh_s"] > 0.0
    assert not (repo / "demo_marker").exists()
    assert bench_demo_fresh(tmp_path / "not_a_repo") == {}


def test_precompile_parts_run():
    """Each part that the precompile step compiles in a child process runs here without error (a child's
    failure is otherwise only seen as a slower final pass); an unknown part is refused."""
    from mjgait.cli.precompile import PARTS, compile_part

    for part in PARTS:
        compile_part(part)
    with pytest.raises(ValueError, match="unknown part"):
        compile_part("nothing")


def test_precompile_refuses_unknown_arguments():
    from mjgait.cli.precompile import main

    assert main(["--no-such-option"]) == 2


def test_precompile_skips_the_parallel_parts_once_cached() -> None:
    """After a warm-up the cache holds the integrator and the MuJoCo loop for these sources, which is what
    lets ``warm_up`` skip the parallel parts (three processes that would only load the cache again)."""
    from mjgait.cli.precompile import _already_cached, warm_up

    warm_up(parallel=False)
    assert _already_cached()


def test_precompile_writes_the_bytecode_of_what_it_imports(tmp_path, monkeypatch) -> None:
    """``write_bytecode`` (``precompile --bytecode``, after ``pip install --no-compile``) writes the .pyc of a
    module it imports that has none, and leaves an up-to-date one as it is; a name that does not import is
    skipped, not an error."""
    import importlib.util
    import sys

    from mjgait.cli.precompile import write_bytecode

    src = tmp_path / "mjgait_bytecode_probe.py"
    src.write_text("VALUE = 3\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(sys, "dont_write_bytecode", True)  # as under PYTHONDONTWRITEBYTECODE=1: import writes none
    pyc = importlib.util.cache_from_source(str(src))
    try:
        n = write_bytecode(("mjgait_bytecode_probe", "no_such_module_for_mjgait"))
        assert n > 1  # the probe and the modules already loaded
        assert (tmp_path / "__pycache__").is_dir() and Path(pyc).is_file()
        stamp = Path(pyc).stat().st_mtime_ns
        write_bytecode(("mjgait_bytecode_probe",))
        assert Path(pyc).stat().st_mtime_ns == stamp  # up to date: not written again
    finally:
        sys.modules.pop("mjgait_bytecode_probe", None)
