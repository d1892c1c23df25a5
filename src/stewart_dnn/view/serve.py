"""``stewart-dnn live``'s server: the page (:class:`~.live.LivePage`) and the loop, in a
process of its own (:class:`~.process.LiveProcess`) or in a thread of this one
(:class:`~.live.LiveLoop`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .live import LiveLoop, LivePage
from .process import LiveProcess

__all__ = ["serve_live"]


def serve_live(scenario: str | Path, plant: str = "kinematic", port: int = 8080,
               host: str = "127.0.0.1", block: bool = True, process: bool = True,
               priority: str = "auto") -> tuple[Any, LivePage]:
    """Run ``scenario``'s controller live and serve its page on ``http://host:port``;
    with ``block``, until Ctrl-C. The loop runs in a process of its own at ``priority``
    (:class:`~stewart_dnn.view.process.LiveProcess`), or with ``process=False`` in a thread
    of this one (:meth:`LiveLoop.start`). Returns the server and the page (``block=False``:
    the caller stops them, ``page.close()`` then ``server.stop()``)."""
    from ._server import start_server

    if process:
        loop: Any = LiveProcess(scenario, plant, priority)
    else:
        loop = LiveLoop(scenario, plant)
    loop.start()
    try:
        server = start_server(host, port)
    except BaseException:
        loop.stop()
        raise
    try:
        page = LivePage(server, loop)
        page.start()
    except BaseException:
        loop.stop()
        server.stop()
        raise
    if block:
        from ._server import serve_forever

        where = f"loop priority {loop.priority}" if process else "loop in a thread"
        serve_forever(server, f"live {scenario} ({where})", page.close)
    return server, page
