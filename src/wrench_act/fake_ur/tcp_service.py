"""The accept loop every TCP server of the fake shares: a loopback listener, one thread per client, bounded close."""

import socket
import threading

ACCEPT_POLL_S = 0.2  # how often the accept loop looks at the stop flag (s)


class TcpService:
    """Listens on (host, port); `serve_client(sock)` runs on its own thread for each client."""

    name = "tcp"
    client_timeout_s = 0.2  # socket timeout of each client connection (s)

    def __init__(self, host: str, port: int) -> None:
        self.host, self.port = host, port
        self._stopping = threading.Event()
        self._listener: socket.socket | None = None
        self._threads: list[threading.Thread] = []

    def start(self) -> None:
        self._listener = socket.create_server((self.host, self.port))
        self._listener.settimeout(ACCEPT_POLL_S)
        self._spawn(self._accept, f"{self.name}-accept")

    def _spawn(self, target, name: str, *args: object) -> None:
        thread = threading.Thread(target=target, args=args, name=name, daemon=True)
        self._threads.append(thread)
        thread.start()

    def _accept(self) -> None:
        assert self._listener is not None
        while not self._stopping.is_set():
            try:
                sock, _ = self._listener.accept()
            except TimeoutError:
                continue
            except OSError:
                break
            sock.settimeout(self.client_timeout_s)
            self._spawn(self.serve_client, f"{self.name}-client", sock)

    def serve_client(self, sock: socket.socket) -> None:
        raise NotImplementedError

    @property
    def stopping(self) -> bool:
        return self._stopping.is_set()

    def close(self) -> None:
        self._stopping.set()
        if self._listener is not None:
            self._listener.close()
        for thread in self._threads:
            thread.join(timeout=1.0)
