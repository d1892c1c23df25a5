"""``stewart-dnn view`` and ``live``: the browser pages (:mod:`stewart_dnn.view`; the 'view'
extra, imported by these commands only)."""

from __future__ import annotations

import argparse
from typing import Any

from ..scenarios import SHIPPED_SCENARIOS
from .common import count, path_arg


def host_arg(text: str) -> str:
    """An argparse type: an address or a host name to serve on (``view.access.check_host``)."""
    from ..view.access import check_host  # the standard library only

    try:
        return check_host(text, flag="")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix(": ")) from None


def _serve_options(parser: Any) -> None:
    """``--port`` and ``--host``, as ``view`` and ``live`` both serve a page."""
    parser.add_argument("--port", type=count(0, 65535), default=8080,
                        help="port of the page (default 8080; 0: a free one)")
    parser.add_argument("--host", type=host_arg, default="127.0.0.1",
                        help="address to serve on (default 127.0.0.1: this machine only; "
                        "another one, e.g. 0.0.0.0 for every one: with a warning)")


def add_parsers(sub: Any) -> None:
    viw = sub.add_parser("view", help="a saved run (simulate --out DIR) in the browser: 3-D, "
                         "time slider, error / leg speed / status plots (the 'view' extra)")
    viw.add_argument("run_dir", type=path_arg, metavar="RUN_DIR",
                     help="a directory written by --out")
    _serve_options(viw)
    viw.set_defaults(func=_view)

    liv = sub.add_parser("live", help="the controller running live, steered from the browser: "
                         "drag the target, tune η, K, the orientation gain (the 'view' extra)")
    liv.add_argument("scenario", help=" | ".join(SHIPPED_SCENARIOS) + " (shipped) | "
                     "path/to/scenario.toml")
    liv.add_argument("--plant", choices=["kinematic", "mujoco"], default="kinematic",
                     help="what the commands drive (default kinematic: ideal legs)")
    _serve_options(liv)
    liv.add_argument("--priority", choices=["auto", "realtime", "high", "normal"],
                     default="auto",
                     help="scheduling priority of the loop's own process (default auto: "
                          "SCHED_FIFO where allowed, else nice -10 where allowed, else "
                          "normal; realtime or high that is not allowed: an error)")
    liv.set_defaults(func=_live)


def _view(args: argparse.Namespace) -> int:
    from ..view.run import serve_run  # viser: imported by this command only

    serve_run(args.run_dir, port=args.port, host=args.host)
    return 0


def _live(args: argparse.Namespace) -> int:
    from ..view.serve import serve_live  # viser: imported by this command only

    serve_live(args.scenario, plant=args.plant, port=args.port, host=args.host,
               priority=args.priority)
    return 0
