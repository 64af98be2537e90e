"""A meshcat server (meshcat's own ZeroMQ/websocket bridge) that listens on 127.0.0.1 only.

meshcat's `meshcat-server` binds its ZeroMQ socket to 127.0.0.1 but its web server to every
interface; this one binds both to loopback. Run as `python -m spacetime.views.meshcat_server --web-port
7000 --zmq-port 6000`: each port is the first one tried, the next ones are taken if it is in use
(web port 0: any free port).
It prints `zmq_url=...` and `web_url=...` on stdout (as meshcat-server does), then serves until killed.
With `--parent-pid PID` it also ends when that process ends, however it ends (SIGKILL included): a
thread watches its own parent process id, which changes when the parent dies and the server is
handed to init. (Linux's PR_SET_PDEATHSIG is tied to the thread that started the server, which in
a program that calls `live_view` from a worker thread ends long before the program.)
"""

from __future__ import annotations

import argparse
import os
import threading
import time

import tornado.httpserver
import tornado.netutil
import tornado.web
from meshcat.servers import zmqserver

LOOPBACK = "127.0.0.1"
PARENT_POLL_S = 0.25  # how often the server looks whether the process that started it still runs


class _LoopbackApplication(tornado.web.Application):
    port = None  # the port it listens on, read from the socket (0 asks the system for a free one)

    def listen(self, port, address=LOOPBACK, **kwargs):  # meshcat calls listen(port): all interfaces
        if not 0 <= port <= 65535:  # the system would take 70000 as 4464, and -1 as "any port"
            raise OSError(f"port {port} is not between 0 and 65535")
        sockets = tornado.netutil.bind_sockets(port, address=address)
        server = tornado.httpserver.HTTPServer(self, **kwargs)
        server.add_sockets(sockets)
        self.port = sockets[0].getsockname()[1]
        return server


class _LoopbackBridge(zmqserver.ZMQWebSocketBridge):
    def make_app(self):
        return _LoopbackApplication([
            (r"/static/(.*)", zmqserver.StaticFileHandlerNoCache,
             {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML}),
            (r"/", zmqserver.WebSocketHandler, {"bridge": self}),
        ])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--web-port", type=int, default=zmqserver.DEFAULT_FILESERVER_PORT)
    parser.add_argument("--zmq-port", type=int, default=zmqserver.DEFAULT_ZMQ_PORT)
    parser.add_argument("--parent-pid", type=int, help="end when this process (the one that started it) ends")
    args = parser.parse_args(argv)
    if args.parent_pid is not None:
        _end_with(args.parent_pid)
    # The bridge searches upwards from these module defaults when a port is taken.
    zmqserver.DEFAULT_FILESERVER_PORT, zmqserver.DEFAULT_ZMQ_PORT = args.web_port, args.zmq_port
    bridge = _LoopbackBridge(host=LOOPBACK)
    # meshcat's URL names the port it asked for; the page is at the one the socket was given.
    bridge.fileserver_port = bridge.app.port
    bridge.web_url = f"http://{LOOPBACK}:{bridge.app.port}/static/"
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


def _end_with(parent: int) -> None:
    """Exit as soon as `parent` is no longer this process's parent (it ended)."""
    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(0)  # no cleanup to wait for: the sockets close with the process

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


if __name__ == "__main__":
    main()
