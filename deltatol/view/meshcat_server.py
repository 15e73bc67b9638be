"""meshcat's server bound to one host, ending with the process that started it.

Run by :class:`deltatol.view.visualization.Scene` as ``python -m deltatol.view.meshcat_server --parent PID``.
meshcat 0.3's own server binds its web port on every interface (tornado's default) and
outlives a killed parent (it starts in a new session, its cleanup is an ``atexit`` hook). Here:

- the zmq command socket is bound to 127.0.0.1 always (it takes scene commands from anyone who
  reaches it), the web server (page and websocket) to ``--host`` (default 127.0.0.1);
- the server ends when its parent does: Linux's ``PR_SET_PDEATHSIG`` (with ``--die-with-parent``)
  kills it at once, and a watchdog ends it within 0.5 s when its parent pid has gone (any POSIX).

It prints ``zmq_url=...`` and ``web_url=...`` on stdout, then sends its output to /dev/null.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import os
import signal
import sys

#: the zmq socket's host: the commands never leave the machine
ZMQ_HOST = "127.0.0.1"
#: how often the watchdog looks for the parent [s]
WATCHDOG_PERIOD = 0.5
_PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int, kernel: bool) -> None:
    """Ask Linux to SIGKILL this process when its parent ends (``kernel``); exit now if it has."""
    if kernel and sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:  # the parent ended before the request took effect
        os._exit(0)


def url_host(host: str) -> str:
    """``host`` as written in a URL (an IPv6 address in brackets)."""
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--parent", type=int, required=True, help="pid of the process the server ends with")
    parser.add_argument("--host", default="127.0.0.1", help="address of the web server (page and websocket)")
    parser.add_argument("--die-with-parent", action="store_true", help="Linux: PR_SET_PDEATHSIG as well")
    args = parser.parse_args(argv)
    die_with_parent(args.parent, args.die_with_parent)

    import tornado.ioloop
    import tornado.web
    from meshcat.servers import zmqserver

    web_host = args.host

    class LocalApplication(tornado.web.Application):
        def listen(self, port: int, address: str | None = None, **kwargs: object):  # type: ignore[no-untyped-def,override]
            return super().listen(port, address=web_host, **kwargs)  # type: ignore[arg-type]

    class LocalBridge(zmqserver.ZMQWebSocketBridge):  # type: ignore[misc]
        def make_app(self) -> tornado.web.Application:
            static = {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML}
            return LocalApplication(
                [
                    (r"/static/(.*)", zmqserver.StaticFileHandlerNoCache, static),
                    (r"/", zmqserver.WebSocketHandler, {"bridge": self}),
                ]
            )

    bridge = LocalBridge(host=ZMQ_HOST)
    bridge.web_url = f"http://{url_host(web_host)}:{bridge.fileserver_port}/static/"
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}", flush=True)
    quiet = os.open(os.devnull, os.O_WRONLY)
    os.dup2(quiet, 1)  # nobody reads these pipes from now on: a full pipe must not block the server
    os.dup2(quiet, 2)

    def watchdog() -> None:
        if os.getppid() != args.parent:
            os._exit(0)

    tornado.ioloop.PeriodicCallback(watchdog, WATCHDOG_PERIOD * 1000).start()
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


if __name__ == "__main__":
    main()
