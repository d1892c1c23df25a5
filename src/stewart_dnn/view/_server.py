"""Starting and holding the viser server of ``view`` and ``live``."""

from __future__ import annotations

import socket
import sys
import time
from collections.abc import Callable
from typing import Any

from ..errors import StewartDnnError
from .access import Guard, check_host, install_guard, warn_if_exposed

__all__ = ["EXTRA", "require_viser", "start_server", "serve_forever"]

EXTRA = "pip install 'stewart-dnn[view]'"


def require_viser() -> Any:
    """The ``viser`` module, or a :class:`StewartDnnError` naming the ``view`` extra."""
    try:
        import viser
    except ImportError:
        raise StewartDnnError(f"stewart-dnn view / live need the 'view' extra ({EXTRA}); "
                              "missing: viser") from None
    return viser


def _check_bindable(host: str) -> None:
    """Refuse at once an address this machine cannot listen on (viser would try a thousand
    ports on it before giving up)."""
    try:
        infos = socket.getaddrinfo(host, 0, type=socket.SOCK_STREAM)
        with socket.socket(infos[0][0], socket.SOCK_STREAM) as s:
            s.bind(infos[0][4])
    except OSError as exc:
        raise StewartDnnError(f"--host: cannot serve on {host!r}: {exc}") from None


def start_server(host: str, port: int) -> Any:
    """A running ``viser.ViserServer`` on ``host:port`` (``port`` 0: a free one; a busy one:
    viser takes the next free one, :meth:`get_port` says which), answering only its own
    URL (:class:`~.access.Guard`, kept as ``server.stewart_guard``; its ``url`` has the
    token). ``host`` is checked first (:func:`~.access.check_host`: ``ValueError``)."""
    host = check_host(host)
    if not 0 <= int(port) <= 65535:
        raise ValueError(f"--port: expected 0..65535, got {port}")
    viser = require_viser()
    _check_bindable(host)
    warn_if_exposed(host)
    try:
        server = viser.ViserServer(host=host, port=int(port), label="stewart-dnn",
                                   verbose=False)
    except OSError as exc:
        raise StewartDnnError(f"cannot serve on {host}:{port}: {exc}") from None
    guard = Guard(host, server.get_port())
    try:
        install_guard(server, guard)
    except BaseException:
        server.stop()
        raise
    server.stewart_guard = guard
    return server


def serve_forever(server: Any, what: str, close: Callable[[], None]) -> None:
    """Print the page's address and serve it until Ctrl-C (or SIGTERM), then stop."""
    print(f"stewart-dnn {what}: open {server.stewart_guard.url} (Ctrl-C stops)",
          file=sys.stderr, flush=True)
    try:
        while True:
            time.sleep(3600.0)
    finally:
        close()
        server.stop()
