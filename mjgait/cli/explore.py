"""Command line of the explorer: ``python -m mjgait.explore [--host H] [--port P] [--no-browser] [--allow-remote]``.

The page has no authentication: anyone who can reach the port can run solves on this machine.
So it listens on this machine only (loopback) unless ``--allow-remote`` says otherwise.
"""

from __future__ import annotations

import argparse
import ipaddress
import sys
from typing import Sequence

__all__ = ["main", "build_parser", "check_host"]


class _BadInput(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise _BadInput(message)


def _port(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--port must be an integer, got {text!r}") from None
    if not 0 <= n <= 65535:
        raise argparse.ArgumentTypeError(f"--port must be in 0..65535, got {n}")
    return n


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m mjgait.explore", description=(
        "Serve the interactive explorer: sliders for crouch, push-off and hip stiffness, the gait "
        "re-solved on every move, the walker animated, measures, Floquet multipliers, maps and a "
        "MuJoCo cross-check. Works offline."))
    p.add_argument("--host", default="127.0.0.1", help=(
        "address to listen on (default 127.0.0.1, this machine only); any other than a loopback "
        "address (127.x, ::1, localhost) needs --allow-remote; '' or 0.0.0.0 is every interface"))
    p.add_argument("--port", type=_port, default=8765, help="port (default 8765; 0 picks a free one)")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser tab")
    p.add_argument("--allow-remote", action="store_true", help=(
        "allow a --host other than loopback: the page has no authentication, so anyone who can "
        "reach the port can use it"))
    return p


def _is_loopback(host: str) -> bool:
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_host(host: str, allow_remote: bool) -> tuple[str, str, str | None]:
    """(address to bind, host for the printed URL, warning or None) of ``--host``; a host that is not
    loopback without ``allow_remote`` is a _BadInput naming the flag."""
    every = host in ("", "0.0.0.0", "::")
    shown = "every network interface" if every else repr(host)
    if _is_loopback(host):
        return host, host, None
    if not allow_remote:
        raise _BadInput(f"--host {host!r} would listen on {shown}, and the page has no authentication: "
                        "add --allow-remote to do it anyway, or leave --host out (this machine only)")
    warning = (f"mjgait.explore: warning: listening on {shown}; the page has no authentication: anyone "
               "who can reach this port can use it")
    if every:
        return ("::" if host == "::" else "0.0.0.0"), "127.0.0.1", warning
    return host, host, warning


def _open_when_started(server, url: str, timeout_s: float = 600.0) -> None:
    """Open the page in a browser once the server answers (it warms the analytic code up first)."""
    import time
    import webbrowser

    t0 = time.monotonic()
    while not server.started:
        if server.should_exit or time.monotonic() - t0 > timeout_s:
            return
        time.sleep(0.1)
    webbrowser.open(url)


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        bind, url_host, warning = check_host(args.host, args.allow_remote)
    except _BadInput as e:
        print(f"mjgait.explore: error: {e}", file=sys.stderr)
        return 2
    try:
        import uvicorn

        from mjgait.explore.server import create_app
    except ImportError as e:
        print(f"mjgait.explore: error: {e.name} is not installed: pip install 'mjgait[explore]'", file=sys.stderr)
        return 2
    import socket

    sock = socket.socket(socket.AF_INET6 if ":" in bind else socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((bind, args.port))
    except OSError as e:
        print(f"mjgait.explore: error: cannot listen on {args.host or bind}:{args.port}: {e.strerror}",
              file=sys.stderr)
        return 2
    port = sock.getsockname()[1]
    if warning:
        print(warning, file=sys.stderr)
    host = f"[{url_host}]" if ":" in url_host else url_host
    url = f"http://{host}:{port}/"
    print(f"mjgait explorer at {url} (Ctrl-C to stop)", file=sys.stderr, flush=True)
    # a request still waiting for a worker at Ctrl-C or SIGTERM gets 5 s, then the workers are stopped
    server = uvicorn.Server(uvicorn.Config(create_app(), log_level="warning", timeout_graceful_shutdown=5))
    if not args.no_browser:
        import threading

        threading.Thread(target=_open_when_started, args=(server, url), daemon=True).start()
    server.run(sockets=[sock])
    return 0
