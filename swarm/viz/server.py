"""The viser server of the live view and the replay: host and port checked before use, one-line
errors, never a hang.

- ``port``: 0..65535 (0: a free port the system picks); when it is busy the next free one
  (up to 100 further) is taken, and the address actually served is ``url(server)``.
- ``host``: an IP address or a name that resolves; 127.0.0.1 unless asked. A host beyond
  loopback (e.g. 0.0.0.0, every interface) is served when asked, with a one-line warning on
  stderr: the view has no authentication.
- A failure (an address that is not this machine's, a port below 1024 without the right, viser
  not starting) is a :class:`swarm.config.ConfigError` naming the flags; viser is only started on
  an address that was just bound, and its start is waited for at most ``START_TIMEOUT`` seconds
  (viser's own thread waits forever when its bind fails).
"""

from __future__ import annotations

import contextlib
import errno
import io
import ipaddress
import re
import socket
import sys
import threading
from typing import Any

from swarm.config import ConfigError

START_TIMEOUT = 30.0
PORT_TRIES = 100
_HOSTNAME = re.compile(r"^(?=.{1,253}$)[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?(\.[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?)*$")


def _short(text: Any, limit: int = 60) -> str:
    s = repr(text)
    return s if len(s) <= limit else s[: limit - 3] + "..."


def check_port(port: Any) -> int:
    """``port`` as an int in 0..65535, else a ConfigError naming ``--port``."""
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ConfigError(f"--port {_short(port)}: expected a port number 0..65535 (0: any free port)")
    return port


def resolve_host(host: Any) -> list[ipaddress.IPv4Address | ipaddress.IPv6Address]:
    """The addresses of ``host`` (an IP address or a resolvable name), else a ConfigError naming ``--host``."""
    if not isinstance(host, str) or not host:
        raise ConfigError(f"--host {_short(host)}: expected an IP address (e.g. 127.0.0.1) or a host name")
    try:
        return [ipaddress.ip_address(host)]
    except ValueError:
        pass
    if re.fullmatch(r"[0-9.]+", host):
        raise ConfigError(f"--host {_short(host)}: not an IPv4 address (four numbers 0..255, e.g. 127.0.0.1)")
    if not _HOSTNAME.match(host):
        raise ConfigError(f"--host {_short(host)}: expected an IP address (e.g. 127.0.0.1) or a host name")
    try:
        infos = socket.getaddrinfo(host, None, proto=socket.IPPROTO_TCP)
    except (socket.gaierror, UnicodeError) as e:
        raise ConfigError(f"--host {_short(host)}: cannot resolve it ({getattr(e, 'strerror', None) or e})") from None
    return list(dict.fromkeys(ipaddress.ip_address(i[4][0].split("%")[0]) for i in infos))


def is_loopback(host: str) -> bool:
    """Whether every address of ``host`` is a loopback address (127.0.0.0/8, ::1)."""
    return all(a.is_loopback for a in resolve_host(host))


def free_port(host: str, port: int) -> int:
    """The first port from ``port`` on that binds on ``host`` (``port`` 0: 0, the system picks);
    a bind error other than "in use" is a ConfigError naming host and port."""
    family = socket.AF_INET6 if resolve_host(host)[0].version == 6 else socket.AF_INET
    last = port if port == 0 else min(port + PORT_TRIES, 65536) - 1
    for p in range(port, last + 1):
        with socket.socket(family, socket.SOCK_STREAM) as s:
            try:
                s.bind((host, p))
                return p
            except OSError as e:
                if e.errno == errno.EADDRINUSE:
                    continue
                raise ConfigError(f"--host {host} --port {p}: cannot serve the viewer there ({e.strerror or e})") from None
    raise ConfigError(f"--port {port}: ports {port}..{last} are all in use on {host}; choose another --port")


def start_server(host: str = "127.0.0.1", port: int = 8080) -> Any:
    """A viser server on ``host``:``port`` (or the next free port), checked as the module says,
    its banner silenced."""
    check_port(port)
    loopback = is_loopback(host)
    p = free_port(host, port)
    made: dict[str, Any] = {}

    def start() -> None:
        import viser

        try:
            with contextlib.redirect_stdout(io.StringIO()):
                made["server"] = viser.ViserServer(host=host, port=p, verbose=False)
        except BaseException as e:  # noqa: BLE001 - reported on the caller's thread
            made["error"] = e

    t = threading.Thread(target=start, name="swarm-viewer-start", daemon=True)
    t.start()
    t.join(START_TIMEOUT)
    if "server" not in made:
        why = made.get("error")
        raise ConfigError(f"--host {host} --port {p}: the viewer did not start"
                          + (f" ({getattr(why, 'strerror', None) or why})" if why else f" within {START_TIMEOUT:g} s"))
    server = made["server"]
    if not loopback:
        print(f"swarm: warning: the view at {url(server)} has no authentication: anyone who can reach this "
              "machine on that port can watch and control the run", file=sys.stderr, flush=True)
    return server


def url(server: Any) -> str:
    """The address ``server`` serves (IPv6 hosts in brackets)."""
    host = server.get_host()
    return f"http://[{host}]:{server.get_port()}" if ":" in host else f"http://{host}:{server.get_port()}"


def stop_server(server: Any) -> None:
    """Stop ``server``, its banner silenced."""
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()
