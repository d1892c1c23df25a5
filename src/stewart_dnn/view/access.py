"""Who may use a page of ``view`` and ``live``: its own origin, its own ``Host``, its token.

A page steers a rig, so it answers only the URL it prints, ``http://HOST:PORT/?token=T``
(as Jupyter does): a request whose ``Host`` is not that authority (DNS rebinding), a
websocket whose ``Origin`` is another site, or either without the run's token is answered
``403 Forbidden`` before viser sees it. The browser keeps the token in a cookie of that
authority (``HttpOnly; SameSite=Strict``) once it opened the printed URL, because viser's
client opens its websocket without the URL's query. Nothing here imports viser.
"""

from __future__ import annotations

import http
import http.cookies
import ipaddress
import re
import secrets
import socket
import sys
from collections.abc import Callable
from typing import Any
from urllib.parse import parse_qs, urlsplit

__all__ = ["check_host", "is_loopback", "Guard", "install_guard", "warn_if_exposed"]

_LABEL = re.compile(r"^(?!-)[A-Za-z0-9-]{1,63}(?<!-)$")
_WILDCARDS = ("0.0.0.0", "::")


def check_host(text: str, flag: str = "--host") -> str:
    """``text`` as an address to serve on: an IP address or a host name (RFC 1123 labels),
    with no whitespace; else a ``ValueError`` naming ``flag``."""
    shown = repr(text[:60])
    if not text or text != text.strip() or any(c.isspace() for c in text):
        raise ValueError(f"{flag}: expected an address or a host name, got {shown}")
    try:
        return str(ipaddress.ip_address(text))
    except ValueError:
        pass
    name = text[:-1] if text.endswith(".") else text
    if len(name) > 253 or not all(_LABEL.match(label) for label in name.split(".")):
        raise ValueError(f"{flag}: expected an address or a host name, got {shown}")
    if name.replace(".", "").isdigit():  # "1.2.3" is no address and no name
        raise ValueError(f"{flag}: expected an address or a host name, got {shown}")
    return name.lower()


def is_loopback(host: str) -> bool:
    """Whether ``host`` (checked by :func:`check_host`) is this machine only."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _authority(host: str, port: int) -> str:
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


def _is_ip(name: str) -> bool:
    try:
        ipaddress.ip_address(name.strip("[]"))
    except ValueError:
        return False
    return True


class Guard:
    """The page's gate: the authorities it answers (``HOST:PORT``; for a wildcard bind, this
    machine's names and any IP literal, none of which a rebinding site can be), and the
    run's token (:attr:`token`, :attr:`url`)."""

    def __init__(self, host: str, port: int, token: str | None = None) -> None:
        self.port = int(port)
        self.token = token or secrets.token_urlsafe(24)
        self.wildcard = host in _WILDCARDS
        shown = socket.gethostname().lower() if self.wildcard else host
        self.authority = _authority(shown, self.port)
        self.names = {self.authority}
        if self.wildcard:
            self.names |= {_authority(n.lower(), self.port)
                           for n in ("localhost", socket.gethostname(), socket.getfqdn())}
        self.cookie = f"stewart-dnn-token-{self.port}"

    @property
    def url(self) -> str:
        """The URL to open (the only one served)."""
        return f"http://{self.authority}/?token={self.token}"

    def _host_ok(self, value: str | None) -> bool:
        if not value:
            return False
        value = value.strip().lower()
        if value in self.names:
            return True
        if not self.wildcard:
            return False
        name, _, port = value.rpartition(":")
        return port == str(self.port) and _is_ip(name)

    def _token_of(self, request: Any) -> tuple[str | None, bool]:
        """The token a request carries, and whether it came in the query."""
        query = parse_qs(urlsplit(request.path).query).get("token")
        if query:
            return query[0], True
        jar: http.cookies.SimpleCookie = http.cookies.SimpleCookie()
        for header in request.headers.get_all("Cookie"):
            try:
                jar.load(header)
            except http.cookies.CookieError:
                continue
        morsel = jar.get(self.cookie)
        return (morsel.value if morsel is not None else None), False

    def refusal(self, request: Any) -> str | None:
        """Why ``request`` (a ``websockets`` ``Request``) is refused, or ``None``."""
        hosts, origins = (request.headers.get_all(k) for k in ("Host", "Origin"))
        if len(hosts) != 1 or not self._host_ok(hosts[0]):
            return "foreign Host"
        host = hosts[0]
        if len(origins) > 1:
            return "foreign Origin"
        origin = origins[0] if origins else None
        upgrade = any(v.lower() == "websocket" for v in request.headers.get_all("Upgrade"))
        if origin is not None or upgrade:
            parts = urlsplit(origin or "")
            if parts.scheme != "http" or not self._host_ok(parts.netloc) \
                    or parts.netloc.lower() != host.strip().lower():
                return "foreign Origin"
        token, _ = self._token_of(request)
        if token is None or not secrets.compare_digest(token.encode(), self.token.encode()):
            return "no or wrong token"
        return None

    def wrap(self, inner: Callable[..., Any] | None) -> Callable[..., Any]:
        """A ``process_request`` hook: refuse (403), else ``inner``'s answer, which sets the
        token's cookie when the token came in the URL."""

        def process_request(connection: Any, request: Any) -> Any:
            why = self.refusal(request)
            if why is not None:
                return connection.respond(http.HTTPStatus.FORBIDDEN, f"403 Forbidden: {why}\n")
            response = inner(connection, request) if inner is not None else None
            if response is not None and self._token_of(request)[1]:
                response.headers["Set-Cookie"] = (f"{self.cookie}={self.token}; Path=/; "
                                                  "HttpOnly; SameSite=Strict")
            return response

        return process_request


def _listening_servers(port: int) -> list[Any]:
    """The ``websockets`` servers of this process listening on ``port``."""
    import gc

    from websockets.asyncio.server import Server

    found = []
    for obj in gc.get_objects():
        try:
            ours = isinstance(obj, Server)
        except ReferenceError:  # a weak proxy whose object is gone: not a server
            continue
        if ours:
            try:
                ports = {s.getsockname()[1] for s in obj.sockets}
            except (OSError, RuntimeError, AttributeError):
                continue
            if port in ports:
                found.append(obj)
    return found


def install_guard(server: Any, guard: Guard) -> None:
    """Put ``guard`` in front of a running ``viser.ViserServer``: its ``websockets``
    server's ``process_request`` (read per connection) becomes ``guard.wrap`` of viser's
    own, then any client that connected before is dropped. Viser offers no option for
    this; when its server cannot be found the page is not served (``RuntimeError``)."""
    servers = _listening_servers(guard.port)
    if len(servers) != 1:
        raise RuntimeError(f"cannot guard the page on port {guard.port}: found "
                           f"{len(servers)} websockets servers there")
    ws = servers[0]
    ws.process_request = guard.wrap(ws.process_request)
    server._websock_server.disconnect_all_clients()


def warn_if_exposed(host: str) -> None:
    """A warning on stderr when ``host`` reaches beyond this machine."""
    if not is_loopback(host):
        where = "every interface" if host in _WILDCARDS else host
        print(f"stewart-dnn: warning: serving on {where}, beyond this machine: "
              "anyone who can reach it and has the page's URL (its token) can steer it",
              file=sys.stderr, flush=True)
