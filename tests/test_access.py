"""The pages of `view` and `live` answer only their own URL: its Host, its origin, its token
(:mod:`stewart_dnn.view.access`), over 127.0.0.1 only."""

from __future__ import annotations

import http.client
import subprocess
import sys
import time
from types import SimpleNamespace

import pytest

from stewart_dnn.view.access import Guard, check_host, is_loopback


@pytest.fixture(scope="module")
def served():
    pytest.importorskip("viser", reason="the 'view' extra is not installed (viser)")
    from stewart_dnn.view._server import start_server

    server = start_server("127.0.0.1", 0)
    try:
        yield server, server.stewart_guard
    finally:
        server.stop()


def _get(port: int, path: str, headers: dict) -> tuple[int, str | None]:
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=20)
    try:
        c.request("GET", path, headers=headers)
        r = c.getresponse()
        r.read()
        return r.status, r.getheader("Set-Cookie")
    finally:
        c.close()


def test_http_is_served_only_with_its_host_and_token(served):
    server, g = served
    port = server.get_port()
    ok, cookie = _get(port, f"/?token={g.token}", {"Host": g.authority})
    assert ok == 200 and cookie is not None and g.token in cookie and "HttpOnly" in cookie
    assert _get(port, "/", {"Host": g.authority, "Cookie": f"{g.cookie}={g.token}"})[0] == 200
    assert _get(port, f"/?token={g.token}", {"Host": f"evil.example:{port}"})[0] == 403
    assert _get(port, f"/?token={g.token}", {"Host": f"localhost:{port + 1}"})[0] == 403
    assert _get(port, "/", {"Host": g.authority})[0] == 403
    assert _get(port, "/?token=wrong", {"Host": g.authority})[0] == 403
    assert _get(port, "/", {"Host": g.authority, "Cookie": f"{g.cookie}=wrong"})[0] == 403


def _ws(g: Guard, origin: str | None, token: str | None, host: str | None = None) -> str:
    import viser
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    headers = {"Cookie": f"{g.cookie}={token}"} if token is not None else {}
    if host is not None:
        headers["Host"] = host
    try:
        with connect(f"ws://{g.authority}/", origin=origin, additional_headers=headers,
                     subprotocols=[f"viser-v{viser.__version__}"], open_timeout=20) as c:
            c.recv(timeout=20)
            return "served"
    except InvalidStatus as exc:
        return str(exc.response.status_code)


def test_a_websocket_is_served_only_to_its_own_origin_with_the_token(served):
    _, g = served
    own = f"http://{g.authority}"
    assert _ws(g, own, g.token) == "served"
    assert _ws(g, "http://evil.example", g.token) == "403"
    assert _ws(g, f"http://localhost:{g.port}", g.token) == "403"
    assert _ws(g, None, g.token) == "403"
    assert _ws(g, own, None) == "403"
    assert _ws(g, own, "wrong") == "403"
    assert _ws(g, own, g.token, host="evil.example") == "403"  # a second Host


def test_the_guard_decides_on_headers_alone():
    g = Guard("127.0.0.1", 8080, token="t0k")

    def req(path: str = "/?token=t0k", **headers: str) -> SimpleNamespace:
        h = {k.replace("_", "-"): v for k, v in headers.items()}
        return SimpleNamespace(path=path, headers=SimpleNamespace(
            get=lambda k, d=None: h.get(k, d),
            get_all=lambda k: [h[k]] if k in h else []))

    assert g.url == "http://127.0.0.1:8080/?token=t0k"
    assert g.refusal(req(Host="127.0.0.1:8080")) is None
    assert g.refusal(req(Host="127.0.0.1:8080", Origin="http://127.0.0.1:8080")) is None
    assert g.refusal(req(Host="evil.example:8080")) == "foreign Host"
    assert g.refusal(req()) == "foreign Host"
    assert g.refusal(req(Host="127.0.0.1:8080", Origin="http://evil.example")) \
        == "foreign Origin"
    assert g.refusal(req("/", Host="127.0.0.1:8080")) == "no or wrong token"
    wild = Guard("0.0.0.0", 8080, token="t0k")
    assert wild.refusal(req(Host="192.168.1.7:8080")) is None  # an IP literal: no rebinding
    assert wild.refusal(req(Host="evil.example:8080")) == "foreign Host"
    assert Guard("::1", 80).url.startswith("http://[::1]:80/?token=")
    assert Guard("127.0.0.1", 1).token != Guard("127.0.0.1", 1).token


@pytest.mark.parametrize("text", ["", " ", "127.0.0.1 ", " localhost", "a b", "1.2.3",
                                  "bad_name", "-x", "x" * 300, "http://127.0.0.1"])
def test_a_malformed_host_is_refused(text):
    with pytest.raises(ValueError, match="--host"):
        check_host(text)


def test_hosts_and_loopback():
    assert check_host("127.0.0.1") == "127.0.0.1"
    assert check_host("LocalHost") == "localhost"
    assert check_host("::1") == "::1"
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("example.org")


@pytest.mark.parametrize("command", ["view", "live"])
@pytest.mark.parametrize("host", ["", "127.0.0.1 "])
def test_a_malformed_host_exits_2_at_once_naming_it(tmp_path, command, host):
    target = str(tmp_path) if command == "view" else "circle"
    t0 = time.monotonic()
    out = subprocess.run([sys.executable, "-m", "stewart_dnn", command, target, "--host", host],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "--host" in out.stderr
    assert time.monotonic() - t0 < 60  # not viser's thousand port tries


def test_a_host_beyond_loopback_is_warned_about(capsys):
    from stewart_dnn.view.access import warn_if_exposed

    warn_if_exposed("127.0.0.1")
    assert capsys.readouterr().err == ""
    warn_if_exposed("0.0.0.0")
    assert "warning: serving on every interface" in capsys.readouterr().err


def test_an_address_not_of_this_machine_is_refused_at_once():
    pytest.importorskip("viser", reason="the 'view' extra is not installed (viser)")
    from stewart_dnn.errors import StewartDnnError
    from stewart_dnn.view._server import start_server

    with pytest.raises(StewartDnnError, match="--host: cannot serve on '192.0.2.1'"):
        start_server("192.0.2.1", 0)  # TEST-NET-1: no interface of this machine has it


@pytest.mark.slow
def test_a_running_live_page_refuses_foreign_clients_and_serves_its_own():
    pytest.importorskip("viser", reason="the 'view' extra is not installed (viser)")
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, str(root / "scripts" / "soak.py"),
                          "--foreign-clients", "12", "--seed", "1"], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "wrongly served 0, wrongly refused 0, refused but not with 403 0, page down 0: ok" \
        in out.stdout
