"""The served simulator's ground truth, for a host on its link: a Unix socket
beside the served port (``<link>.truth``), from which a program reads the
plant's true pose, as a tape measure reads a real robot's.  ``botlab serve
--serial-link PATH`` (with or without ``--firmware``) offers it; ``botlab
umbmark --link serial:PATH --truth PATH.truth`` and ``botlab lab ... --truth``
read it in place of the tape (docs/mbot.md, "The served plant's truth").

One line each way: the request ``pose``, the answer a JSON object with
``time_s`` (the plant's time), ``x_m``, ``y_m`` and ``heading_rad``; anything
else is answered ``{"error": ...}``.  A real board has no such socket.

    >>> with TruthServer("/tmp/mbot.truth", lambda: {"time_s": 1.0, "x_m": 0.5,
    ...                                               "y_m": 0.0, "heading_rad": 0.0}):   # doctest: +SKIP
    ...     TruthProbe("/tmp/mbot.truth").pose()
    (0.5, 0.0, 0.0)
"""

from __future__ import annotations

import json
import math
import os
import socket
import socketserver
import stat
import threading
from pathlib import Path
from typing import Callable

#: What a pose holds, in its order (the answer's keys).
POSE_KEYS: tuple[str, ...] = ("time_s", "x_m", "y_m", "heading_rad")
#: The socket beside a served link: the link's path with this suffix.
SUFFIX = ".truth"
#: How long a probe waits for an answer: a serve answers in microseconds, so
#: this is only for a serve that stopped or hangs.
PROBE_TIMEOUT_S = 5.0
#: The longest a Unix socket's path can be (sockaddr_un's sun_path, less its NUL).
MAX_PATH_BYTES = 107


class TruthUnavailable(RuntimeError):
    """No served plant answers on the socket (none there, or it stopped)."""


def truth_path(link: str | os.PathLike[str]) -> Path:
    """The truth socket of the served link at `link`."""
    return Path(f"{os.fspath(link)}{SUFFIX}")


class _Handler(socketserver.StreamRequestHandler):
    def setup(self) -> None:
        super().setup()
        with self.server.lock:  # type: ignore[attr-defined]
            self.server.connections.add(self.request)  # type: ignore[attr-defined]

    def finish(self) -> None:
        with self.server.lock:  # type: ignore[attr-defined]
            self.server.connections.discard(self.request)  # type: ignore[attr-defined]
        super().finish()

    def handle(self) -> None:
        try:
            self._answer_each_line()
        except OSError:  # the probe went without reading its answers: nothing to tell the serve's user
            pass

    def _answer_each_line(self) -> None:
        for raw in self.rfile:
            request = raw.decode("utf-8", "replace").strip()
            if request == "pose":
                try:
                    pose = self.server.read_pose()  # type: ignore[attr-defined]  # (_Server)
                    answer = {key: float(pose[key]) for key in POSE_KEYS}
                except Exception as error:  # the serve is closing: say so rather than hang up
                    answer = {"error": f"the plant could not be read: {error}"}
            else:
                answer = {"error": f"unknown request {request[:40]!r}: the one request is 'pose'"}
            self.wfile.write((json.dumps(answer) + "\n").encode())


class _Server(socketserver.ThreadingMixIn, socketserver.UnixStreamServer):
    daemon_threads = True

    def __init__(self, path: str, read_pose: Callable[[], dict]) -> None:
        self.read_pose = read_pose
        self.lock = threading.Lock()
        self.connections: set[socket.socket] = set()
        super().__init__(path, _Handler)

    def hang_up(self) -> None:
        """Ends every connection: a probe then reads the end, not silence."""
        with self.lock:
            for connection in self.connections:
                try:
                    connection.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass


class TruthServer:
    """Answers ``pose`` on a Unix socket at `path` from its own thread, with
    read_pose() (a mapping with POSE_KEYS; called from that thread, so it must
    only read what the serve's loop has finished writing).  `path` must not
    exist, or be a socket (a killed serve's: the caller holds the link's lock,
    so no serve still answers on it); anything else there is refused."""

    def __init__(self, path: str | os.PathLike[str], read_pose: Callable[[], dict]) -> None:
        self.path = Path(path)
        if len(os.fsencode(self.path)) > MAX_PATH_BYTES:
            raise ValueError(f"{self.path}: a Unix socket's path holds at most {MAX_PATH_BYTES} bytes; serve at a "
                             f"shorter path for the plant's truth")
        try:
            mode = os.lstat(self.path).st_mode
        except FileNotFoundError:
            pass
        else:
            if not stat.S_ISSOCK(mode):
                raise ValueError(f"{self.path} exists and is not a served plant's truth socket: the truth is "
                                 f"offered there, so move it away")
            os.unlink(self.path)
        self._server = _Server(str(self.path), read_pose)
        self._thread = threading.Thread(target=self._server.serve_forever, kwargs={"poll_interval": 0.1},
                                        name=f"truth {self.path}", daemon=True)
        self._thread.start()
        self.closed = False

    def close(self) -> None:
        """Stops answering and removes the socket (if it is still this one's)."""
        if self.closed:
            return
        self.closed = True
        self._server.shutdown()
        self._server.hang_up()
        self._server.server_close()
        try:
            os.unlink(self.path)
        except FileNotFoundError:
            pass

    def __enter__(self) -> TruthServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def offer_truth(link: str | os.PathLike[str], read_pose: Callable[[], dict]) -> tuple[TruthServer | None, str]:
    """The truth socket beside a served link, and what to say of it: where it
    is, or why there is none (the board is served all the same)."""
    path = truth_path(link)
    try:
        return TruthServer(path, read_pose), f"the plant's ground truth is read at {path} (--truth {path})"
    except (ValueError, OSError) as error:
        return None, f"no ground truth offered: {error}"


class TruthProbe:
    """The plant's true pose from a served simulator's truth socket: the
    ``TruthProbe`` of botlab.robot.protocol.  Connects at first use."""

    def __init__(self, path: str | os.PathLike[str], timeout_s: float = PROBE_TIMEOUT_S) -> None:
        self.path = Path(path)
        self.timeout_s = timeout_s
        self._sock: socket.socket | None = None
        self._file = None

    def _connect(self) -> None:
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        sock.settimeout(self.timeout_s)
        try:
            sock.connect(str(self.path))
        except (FileNotFoundError, ConnectionRefusedError) as error:
            sock.close()
            raise TruthUnavailable(f"--truth {self.path}: no served plant answers there ({error.strerror}); "
                                   f"`botlab serve --serial-link PATH` offers PATH{SUFFIX}") from None
        except OSError as error:
            sock.close()
            raise TruthUnavailable(f"--truth {self.path}: cannot connect: {error.strerror or error}") from None
        self._sock, self._file = sock, sock.makefile("rwb")

    def read(self) -> dict[str, float]:
        """The plant's pose now: POSE_KEYS."""
        if self._file is None:
            self._connect()
        assert self._file is not None
        try:
            self._file.write(b"pose\n")
            self._file.flush()
            line = self._file.readline()
        except TimeoutError:
            self.close()
            raise TruthUnavailable(f"--truth {self.path}: the served plant did not answer within "
                                   f"{self.timeout_s:g} s") from None
        except OSError:  # a broken pipe, a reset: the serve went
            line = b""
        if not line:
            self.close()
            raise TruthUnavailable(f"--truth {self.path}: the serve closed the socket (it stopped)")
        try:
            answer = json.loads(line)
        except ValueError:
            raise TruthUnavailable(f"--truth {self.path}: not a truth socket's answer: {line[:80]!r}") from None
        if "error" in answer:
            raise TruthUnavailable(f"--truth {self.path}: {answer['error']}")
        try:
            pose = {key: float(answer[key]) for key in POSE_KEYS}
        except (KeyError, TypeError, ValueError):
            raise TruthUnavailable(f"--truth {self.path}: the answer lacks {', '.join(POSE_KEYS)}: "
                                   f"{line[:80]!r}") from None
        if not all(math.isfinite(v) for v in pose.values()):
            raise TruthUnavailable(f"--truth {self.path}: the plant's pose is not finite: {pose}")
        return pose

    def pose(self) -> tuple[float, float, float]:
        """(x_m, y_m, heading_rad): the robot's true pose now."""
        p = self.read()
        return p["x_m"], p["y_m"], p["heading_rad"]

    def close(self) -> None:
        if self._file is not None:
            try:
                self._file.close()
            except OSError:  # its unsent request, to a serve that went
                pass
        if self._sock is not None:
            self._sock.close()
        self._sock = self._file = None

    def __enter__(self) -> TruthProbe:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


__all__ = ["POSE_KEYS", "PROBE_TIMEOUT_S", "SUFFIX", "TruthProbe", "TruthServer", "TruthUnavailable",
           "offer_truth", "truth_path"]
