"""The accept loop every TCP server of the fake shares: a loopback listener, one thread per client, bounded close."""

import contextlib
import ipaddress
import socket
import threading
import time
from typing import Self

ACCEPT_POLL_S = 0.2  # how often the accept loop looks at the stop flag (s)
CLOSE_JOIN_S = 2.0  # close() waits at most this long for all of a service's threads together (s)


class TcpService:
    """Listens on (host, port), a loopback address; `serve_client(sock)` runs on its own thread for each client.

    port=0 binds a free port, read it from `.port` after `start()`. `close()` stops accepting, shuts every client
    connection down, and joins the threads within `CLOSE_JOIN_S`.
    """

    name = "tcp"
    client_timeout_s = 0.2  # socket timeout of each client connection (s)

    def __init__(self, host: str, port: int) -> None:
        try:
            loopback = ipaddress.IPv4Address(host).is_loopback
        except ValueError:
            loopback = False
        if not loopback:
            raise ValueError(f"the fake {self.name} server binds only 127.x.x.x loopback addresses, got {host!r}")
        if not 0 <= port <= 65535:
            raise ValueError(f"the fake {self.name} server's port must lie in 0..65535 (0 = a free port), got {port}")
        self.host, self._port = host, port
        self._stopping = threading.Event()
        self._listener: socket.socket | None = None
        self._accept_thread: threading.Thread | None = None
        self._threads: list[threading.Thread] = []  # one per client
        self._clients: set[socket.socket] = set()
        self._clients_lock = threading.Lock()

    @property
    def port(self) -> int:
        """The bound TCP port (the chosen one when constructed with port=0 and started)."""
        return self._port

    def start(self) -> Self:
        if self._listener is not None:
            return self
        try:
            listener = socket.create_server((self.host, self._port))
        except OSError as exc:
            raise OSError(f"the fake {self.name} server cannot bind {self.host}:{self._port}: {exc}") from exc
        listener.settimeout(ACCEPT_POLL_S)
        self._port = listener.getsockname()[1]
        self._listener = listener
        self._stopping.clear()
        self._accept_thread = threading.Thread(target=self._accept, name=f"fake-ur-{self.name}-accept", daemon=True)
        self._accept_thread.start()
        return self

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _accept(self) -> None:
        listener = self._listener
        assert listener is not None
        while not self._stopping.is_set():
            try:
                sock, _ = listener.accept()
            except TimeoutError:
                continue
            except OSError:  # the listener was closed
                break
            sock.settimeout(self.client_timeout_s)
            with self._clients_lock:
                self._clients.add(sock)
            thread = threading.Thread(target=self._serve, args=(sock,), name=f"fake-ur-{self.name}-client", daemon=True)
            self._threads = [t for t in self._threads if t.is_alive()] + [thread]
            thread.start()

    def _serve(self, sock: socket.socket) -> None:
        try:
            self.serve_client(sock)
        except OSError:  # the client went away, or the service is closing
            pass
        finally:
            with self._clients_lock:
                self._clients.discard(sock)
            sock.close()

    def serve_client(self, sock: socket.socket) -> None:
        """Serve one client until it leaves or `stopping`; the socket is closed afterwards."""
        raise NotImplementedError

    @property
    def stopping(self) -> bool:
        return self._stopping.is_set()

    def closing(self) -> None:
        """Called by `close()` after the clients are shut down, before their threads are joined."""

    def close(self) -> None:
        """Stop serving, drop every client, join the threads (bounded). Idempotent."""
        self._stopping.set()
        deadline = time.monotonic() + CLOSE_JOIN_S
        if self._listener is not None:
            self._listener.close()
            self._listener = None
        if self._accept_thread is not None:
            self._accept_thread.join(timeout=CLOSE_JOIN_S)  # no new clients after this
        with self._clients_lock:
            clients = list(self._clients)
        for sock in clients:
            with contextlib.suppress(OSError):
                sock.shutdown(socket.SHUT_RDWR)
        self.closing()
        for thread in self._threads:
            if thread is not threading.current_thread():
                thread.join(timeout=max(0.0, deadline - time.monotonic()))
        self._threads = [t for t in self._threads if t.is_alive()]
