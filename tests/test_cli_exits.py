"""Every command maps its errors to one exit code and one line on stderr (mjgait.cli.common.run_command).

Bad input 2, I/O 3 (a full device included, without Python's "Exception ignored" at exit), an
internal error 4 with the traceback in a log file, Ctrl-C 130 (also while the command is still
being imported); messages name the command as it was typed.
"""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mjgait.cli import crosscheck, paper, run, sweep, walk
from mjgait.gait.periodic import PeriodicGait
from mjgait.walker.params import WalkerParams

REPO = Path(__file__).resolve().parent.parent
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO / "tests"), str(REPO), os.environ.get("PYTHONPATH", "")]))
SMALL = """
[study]
name = "small"
kind = "sweep"
[axis]
param = "crouch_deg"
start = 0.0
min = 0.0
max = 4.0
step = 1.0
edge_tol = 0.5
"""


def _lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


def _one_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    lines = _lines(err)
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.fixture
def no_simulation(monkeypatch):
    import mjgait.gait.continuation

    monkeypatch.setattr(mjgait.gait.continuation, "find_gait", lambda *a, **k: pytest.fail("simulated"))


def _failed_gait() -> PeriodicGait:
    return PeriodicGait(WalkerParams(), "analytic", "not_converged", False, False, None, 1.0, 3,
                        reason="synthetic: no fixed point", solve_time_s=0.1)


def test_internal_error_exit_4_names_a_private_log(tmp_path, capsys, monkeypatch):
    import tempfile

    import mjgait.gait.continuation

    def boom(*a, **k):
        raise RuntimeError("synthetic bug\nsecond line")

    monkeypatch.setattr(mjgait.gait.continuation, "find_gait", boom)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    assert run.main(["--engine", "analytic"], prog="mjgait run") == 4
    line = _one_line(capsys)
    assert line.startswith("mjgait run: internal error: RuntimeError: synthetic bug;") and "second" not in line
    (log,) = tmp_path.glob("mjgait-run-*.log")
    assert str(log) in line
    text = log.read_text()
    assert "Traceback" in text and "synthetic bug" in text and "in boom" in text
    assert stat.S_IMODE(log.stat().st_mode) == 0o600  # made by mkstemp: new, private


def test_two_outputs_naming_one_file_exit_2(tmp_path, capsys, monkeypatch, no_simulation):
    monkeypatch.chdir(tmp_path)
    assert run.main(["--engine", "analytic", "--stick", "a.png", "--plot", "a.png"]) == 2
    assert "--stick and --plot name the same file" in _one_line(capsys)
    assert run.main(["--engine", "analytic", "--stick", "a.png", "--plot", "./a.png"]) == 2
    assert "same file" in _one_line(capsys)
    assert run.main(["--engine", "analytic", "--json", "r.csv", "--export", "./r.csv"]) == 2
    assert "--json and --export name the same file" in _one_line(capsys)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("main, argv", [
    (sweep.main, ["{study}", "--out", ""]),
    (paper.main, ["--out", ""]),
    (crosscheck.main, ["--out", ""]),
    (run.main, ["--json", ""]),
    (walk.main, ["--json", ""]),
])
def test_empty_output_name_exit_2(main, argv, tmp_path, capsys, monkeypatch, no_simulation):
    f = tmp_path / "s.toml"
    f.write_text(SMALL)
    monkeypatch.chdir(tmp_path)
    assert main([a.replace("{study}", str(f)) for a in argv]) == 2
    assert "empty" in _one_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]  # nothing written in the current folder


def test_crosscheck_out_a_file_exit_2(tmp_path, capsys):
    f = tmp_path / "plain"
    f.write_text("x")
    assert crosscheck.main(["--out", str(f), "--only", "crouch"], prog="mjgait crosscheck") == 2
    assert _one_line(capsys).startswith("mjgait crosscheck: error: --out: ")
    assert f.read_text() == "x"


def test_paper_only_without_names_exit_2(tmp_path, capsys):
    assert paper.main(["--out", str(tmp_path / "p"), "--only"], prog="mjgait paper") == 2
    assert _one_line(capsys) == "mjgait paper: error: --only needs at least one study name (see 'mjgait studies')"
    assert not (tmp_path / "p").exists()


def test_paper_usage_error_is_one_line(tmp_path, capsys):
    assert paper.main(["--bogus"], prog="mjgait paper") == 2
    assert _one_line(capsys).startswith("mjgait paper: error: ")
    assert crosscheck.main([], prog="mjgait crosscheck") == 2  # --out is required
    assert _one_line(capsys).startswith("mjgait crosscheck: error: ")


def test_outputs_of_a_gait_that_is_not_periodic_are_said_not_written(tmp_path, capsys, monkeypatch):
    import mjgait.gait.continuation

    monkeypatch.setattr(mjgait.gait.continuation, "find_gait", lambda *a, **k: _failed_gait())
    out = tmp_path / "cycle.csv"
    assert run.main(["--engine", "analytic", "--export", str(out)], prog="mjgait run") == 1
    err = capsys.readouterr().err
    assert "mjgait run: --export: not written: the analytic gait is not periodic (not_converged)" in err
    assert not out.exists()


def test_huge_integer_is_bad_input(tmp_path, capsys):
    from mjgait.walker.params import ParamError

    with pytest.raises(ParamError, match=r"^crouch_deg must be a finite number, got one too large for a float"):
        WalkerParams(crouch_deg=10 ** 400)
    with pytest.raises(ParamError, match="height_m"):
        WalkerParams().scaled(height_m=10 ** 400, mass_kg=70.0)
    assert run.main(["--crouch", "1" + "0" * 400]) == 2  # a 400-digit number on the command line
    assert "finite" in _one_line(capsys)
    f = tmp_path / "w.toml"
    f.write_text('[study]\nname = "w"\nkind = "walk"\n[walk]\nmeasure = "gsn"\nengines = ["analytic"]\n'
                 f"crouch_deg = [{'1' + '0' * 400}]\n")
    assert sweep.main([str(f), "--out", str(tmp_path / "o")]) == 2
    assert "'crouch_deg' must hold finite numbers" in _one_line(capsys)


def test_prog_names_as_typed(capsys):
    assert run.main(["--bogus"]) == 2
    assert _one_line(capsys).startswith("python -m mjgait.run: error: unrecognized arguments: --bogus")
    for argv, prefix in ((["-m", "mjgait.run", "--bogus"], "python -m mjgait.run: error: "),
                         (["-m", "mjgait", "walk", "--bogus"], "python -m mjgait walk: error: "),
                         (["-c", "import sys; from mjgait.cli import main; sys.exit(main())", "sweep", "--bogus"],
                          "mjgait sweep: error: ")):
        r = subprocess.run([sys.executable, *argv], capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and len(_lines(r.stderr)) == 1 and r.stderr.startswith(prefix), r.stderr


@pytest.mark.parametrize("cmd", [
    ["-m", "mjgait", "studies"],
    ["-m", "mjgait", "--version"],
    ["-m", "mjgait", "sweep", "{study}", "--solver", "sweep_doubles:synthetic_find_gait", "--out", "{out}",
     "--workers", "2", "--no-progress"],
])
def test_full_device_is_one_line_exit_3(cmd, tmp_path):
    """Three runs each: the noise at exit ("Exception ignored ...", a second traceback) came and went."""
    f = tmp_path / "s.toml"
    f.write_text(SMALL)
    for i in range(3):
        argv = [a.replace("{study}", str(f)).replace("{out}", str(tmp_path / f"o{i}")) for a in cmd]
        with open("/dev/full", "w") as full:
            r = subprocess.run([sys.executable, *argv], stdout=full, stderr=subprocess.PIPE, text=True, env=ENV,
                               timeout=300)
        assert r.returncode == 3, r.stderr
        lines = _lines(r.stderr)
        assert len(lines) == 1 and "No space left on device" in lines[0], r.stderr
        assert "Exception ignored" not in r.stderr and "Traceback" not in r.stderr


def _imports_started(pid: int) -> bool:
    """numpy's compiled core is mapped: the command's heavy imports (numpy, numba) have begun."""
    try:
        return "_multiarray_umath" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("argv, prog", [(["-m", "mjgait", "run"], "python -m mjgait run"),
                                        (["-m", "mjgait.run"], "python -m mjgait.run")])
def test_ctrl_c_while_importing_is_one_line(argv, prog):
    """SIGINT 0.2 s after the start (later on a loaded machine: once numpy has begun loading, so that
    it lands in the imports and not in the interpreter's own start-up) gives one line and 130.

    The status is 130, or an end by SIGINT itself after the same one line, which a shell reports as the same
    130 (128 + 2): 5 of 150 runs on the 2-core machine ended so, most likely because CPython marks a
    KeyboardInterrupt as unhandled when it passes out of code run through its C API during an extension's
    import, and then ends the process by SIGINT at exit whatever exit code was asked for. An attempt whose
    process had finished before the signal was sent tests nothing and is made again. (A status 0 with nothing
    on stderr, 1 in 60 here, was a Ctrl-C lost in the command's lazy imports, with the gait printed: see
    test_ctrl_c_that_a_command_runs_past_is_still_an_interrupt.)"""
    for _ in range(3):
        p = subprocess.Popen([sys.executable, *argv, "--engine", "analytic"], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        time.sleep(0.2)
        t0 = time.monotonic()
        while not _imports_started(p.pid) and time.monotonic() - t0 < 20:
            time.sleep(0.005)
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            break
        p.communicate(timeout=60)
    out, err = p.communicate(timeout=60)
    assert p.returncode in (130, -signal.SIGINT) and err == f"{prog}: interrupted\n", (p.returncode, err)


@pytest.mark.parametrize("cmd", [["-m", "mjgait", "--version"], ["-m", "mjgait", "studies"]])
def test_closed_stdout_is_one_line_exit_3(cmd):
    r = subprocess.run([sys.executable, *cmd], stderr=subprocess.PIPE, text=True, timeout=120,
                       preexec_fn=lambda: os.close(1))
    assert r.returncode == 3 and _lines(r.stderr) == [f"python -m mjgait{' studies' if 'studies' in cmd else ''}: "
                                                       "error: cannot write to stdout: it is closed"], r.stderr


def test_ctrl_c_that_an_import_turns_into_an_import_error_is_still_an_interrupt(tmp_path, monkeypatch):
    """A SIGINT that lands inside a C extension's import comes out as an ImportError (numpy importing datetime:
    "PyCapsule_Import could not import module"). The command's import turns it back into KeyboardInterrupt,
    and an ImportError without a SIGINT stays what it is. The module here does what such an import does."""
    from mjgait.cli import import_or_interrupt

    (tmp_path / "swallows_sigint.py").write_text(
        "import os, signal, time\n"
        "try:\n"
        "    os.kill(os.getpid(), signal.SIGINT)\n"
        "    time.sleep(5)\n"
        "except KeyboardInterrupt:\n"
        "    raise ImportError('could not import module') from None\n")
    (tmp_path / "plain_import_error.py").write_text("raise ImportError('no such thing')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(KeyboardInterrupt):
        import_or_interrupt("swallows_sigint")
    with pytest.raises(ImportError, match="no such thing"):
        import_or_interrupt("plain_import_error")
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the handler is put back


def test_ctrl_c_that_an_optional_import_swallows_is_still_an_interrupt(tmp_path, monkeypatch):
    """The same ImportError inside an optional import (``try: import x`` / ``except ImportError``) is lost, and
    the import ends normally: the command then ran to its end with status 0 (1 of 60 Ctrl-Cs sent to
    ``python -m mjgait.run`` while it imported, before this was handled). A SIGINT seen during the import is an
    interrupt all the same; an import that swallows an ImportError of its own without a SIGINT is not."""
    from mjgait.cli import import_or_interrupt

    (tmp_path / "optional_swallows_sigint.py").write_text(
        "import os, signal, time\n"
        "try:\n"
        "    try:\n"
        "        os.kill(os.getpid(), signal.SIGINT)\n"
        "        time.sleep(5)\n"
        "    except KeyboardInterrupt:\n"
        "        raise ImportError('could not import module') from None\n"
        "except ImportError:\n"
        "    pass\n")
    (tmp_path / "optional_missing.py").write_text(
        "try:\n    import no_such_module_here\nexcept ImportError:\n    pass\nVALUE = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(KeyboardInterrupt):
        import_or_interrupt("optional_swallows_sigint")
    assert import_or_interrupt("optional_missing").VALUE == 1
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_ctrl_c_that_a_command_runs_past_is_still_an_interrupt(capsys):
    """A Ctrl-C that a command's code turned into another exception, or lost, during a command (the lazy
    imports of ``mjgait run``: a SIGINT inside an optional import's C extension let ``python -m mjgait.run``
    print its gait and end with 0) ends the command as an interrupt: 130 and the one line. Without a SIGINT
    the same commands keep their own codes."""
    from mjgait.cli.common import run_command

    def loses_it(_):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)
        except KeyboardInterrupt:
            pass
        return 0

    def turns_it_into_an_import_error(_):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)
        except KeyboardInterrupt:
            raise ImportError("could not import module") from None

    for act in (loses_it, turns_it_into_an_import_error):
        assert run_command("prog", lambda: None, act) == 130
        assert capsys.readouterr().err == "prog: interrupted\n"
    assert run_command("prog", lambda: None, lambda _: 1) == 1
    assert run_command("prog", lambda: None, lambda _: None) == 0
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
