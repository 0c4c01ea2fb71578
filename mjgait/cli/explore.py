"""Command line of the explorer: ``python -m mjgait.explore [--host H] [--port P] [--no-browser]``."""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

__all__ = ["main", "build_parser"]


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
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1, this machine only)")
    p.add_argument("--port", type=_port, default=8765, help="port (default 8765; 0 picks a free one)")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser tab")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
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

    sock = socket.socket(socket.AF_INET6 if ":" in args.host else socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((args.host, args.port))
    except OSError as e:
        print(f"mjgait.explore: error: cannot listen on {args.host}:{args.port}: {e.strerror}", file=sys.stderr)
        return 2
    port = sock.getsockname()[1]
    host = f"[{args.host}]" if ":" in args.host else args.host
    url = f"http://{host}:{port}/"
    print(f"mjgait explorer at {url} (Ctrl-C to stop)", file=sys.stderr)
    if not args.no_browser:
        import threading
        import webbrowser

        threading.Timer(1.0, webbrowser.open, args=(url,)).start()
    server = uvicorn.Server(uvicorn.Config(create_app(), log_level="warning"))
    server.run(sockets=[sock])
    return 0
