"""The supervisor channel of the mock robot: true pose, placement and events, never via the protocol.

- :class:`Supervisor` is the in-process object (``port.supervisor`` on a ``mock://`` port, and the
  server side of ``khepera mock serve``). Every call takes the lock shared with the serving code and
  first brings the robot up to the current robot time.
- :class:`SupervisorServer` serves a Supervisor on a Unix socket, one JSON object per line:
  request ``{"id": 1, "method": "pose", "args": [], "kwargs": {}}``, answer
  ``{"id": 1, "result": ...}`` or ``{"id": 1, "error": "message"}``.
- :class:`SupervisorClient` has the same methods as Supervisor, over that socket.
- :func:`connect` finds the right one from a pty path (via the registry file that the server writes
  in ``${TMPDIR:-/tmp}/khepera-mock/``), a socket path, a ``mock://`` URL of an open in-process port,
  or a port object.

World frame (docs/architecture.md): mm, origin at the arena's lower-left inner corner, headings in
degrees counter-clockwise from +x.
"""

from __future__ import annotations

import json
import math
import os
import socket
import stat
import threading
from pathlib import Path
from typing import Any, Callable, Optional

from mock_robot import MockRobotError

METHODS = ("place_robot", "place_object", "remove_object", "pose", "object_state", "events", "time", "world")


class SupervisorError(MockRobotError):
    """A supervisor call failed (bad arguments, no server found, connection lost)."""


def _coord(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if isinstance(value, bool) or not math.isfinite(v):
        raise SupervisorError(f"supervisor: {name} must be a finite number, got {value!r}")
    return v


def _plain(value: Any) -> Any:
    """JSON-safe copy of model results (numpy scalars/arrays, tuples) for the socket."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):
        return _plain(value.tolist())
    if hasattr(value, "item"):
        return value.item()
    return value


class Supervisor:
    """In-process supervisor of one mock robot.

    ``sync()`` must bring the robot to the current robot time and return that time; it is called
    with ``lock`` held.
    """

    def __init__(self, model: Any, lock: threading.RLock, sync: Callable[[], float]) -> None:
        self._model = model
        self._lock = lock
        self._sync = sync

    def _call(self, fn: Callable[..., Any], *args: Any) -> Any:
        with self._lock:
            self._sync()
            try:
                return fn(*args)
            except ValueError as exc:
                raise SupervisorError(f"supervisor: {exc}") from None

    def place_robot(self, x: float, y: float, heading: float) -> None:
        """Put the robot at (x, y) mm with this heading (degrees CCW from +x)."""
        args = (_coord("x", x), _coord("y", y), _coord("heading", heading))
        self._call(self._model.place_robot, *args)

    def place_object(self, x: float, y: float) -> None:
        """Put the cylinder on the floor at (x, y) mm."""
        self._call(self._model.place_object, _coord("x", x), _coord("y", y))

    def remove_object(self) -> None:
        """Take the cylinder off the arena (a run without a target): its state becomes ``outside``, where the
        robot neither senses it, bumps into it nor grips it, until :meth:`place_object` puts it back."""
        self._call(self._remove_object)

    def _remove_object(self) -> None:
        m = self._model
        if m._gripper.holding:
            m._gripper.holding = False
        m._obj_state = "outside"
        m._obj_x, m._obj_y = -1000.0, -1000.0  # off the arena
        m._pushing = False
        m._ir_cache = None

    def pose(self) -> dict:
        """True pose ``{"x", "y", "heading"}`` (mm, degrees), not the encoders."""
        return _plain(self._call(self._model.pose))

    def object_state(self) -> dict:
        """The cylinder: ``{"x", "y", "state"}`` with state floor, gripped or outside."""
        return _plain(self._call(self._model.object_state))

    def events(self, since: int = 0) -> list[dict]:
        """Events from index ``since`` on: ``[{"t", "kind", ...}]``."""
        if isinstance(since, bool) or not isinstance(since, int) or since < 0:
            raise SupervisorError(f"supervisor: since must be an integer >= 0, got {since!r}")
        return _plain(self._call(self._model.events, since))

    def time(self) -> float:
        """Robot seconds."""
        with self._lock:
            return float(self._sync())

    def world(self) -> dict:
        """Arena, robot, object and gripper geometry."""
        return _plain(self._call(self._model.world))


# -- registry: pty path -> socket ---------------------------------------------------------------------


def registry_dir() -> Path:
    """The per-user folder of the registry files and supervisor sockets: ``$XDG_RUNTIME_DIR/khepera-mock``
    when that is set (a folder only this user can enter), else ``${TMPDIR:-/tmp}/khepera-mock-<uid>``. Two
    users of one machine never share it; a tool finds only the servers its own user started."""
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime and os.path.isdir(runtime):
        return Path(runtime) / "khepera-mock"
    uid = os.getuid() if hasattr(os, "getuid") else os.getpid()
    return Path(os.environ.get("TMPDIR") or "/tmp") / f"khepera-mock-{uid}"


def ensure_registry_dir() -> Path:
    """Create :func:`registry_dir` (mode 0700) and check that this user owns it and may write there;
    a failure is a :class:`SupervisorError` naming the folder."""
    path = registry_dir()
    try:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
        st = path.stat()
    except OSError as exc:
        raise SupervisorError(f"mock robot registry folder {path}: cannot create it ({exc.strerror or exc})") from None
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        raise SupervisorError(
            f"mock robot registry folder {path}: owned by another user (uid {st.st_uid}); "
            "remove it or set XDG_RUNTIME_DIR or TMPDIR to a folder of your own"
        )
    if not os.access(path, os.W_OK | os.X_OK):
        raise SupervisorError(f"mock robot registry folder {path}: not writable by this user")
    return path


def registry_file(pty: str) -> Path:
    """The registry file for a pty path (``/dev/pts/5`` -> ``dev_pts_5.json``)."""
    name = os.path.realpath(pty).strip("/").replace("/", "_") or "root"
    return registry_dir() / f"{name}.json"


def register_socket(pty: str, socket_path: str, pid: Optional[int] = None) -> Path:
    """Record that the server of ``pty`` listens on ``socket_path``; returns the registry file."""
    ensure_registry_dir()
    path = registry_file(pty)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    try:
        tmp.write_text(json.dumps({"pty": pty, "socket": socket_path, "pid": pid or os.getpid()}))
        os.replace(tmp, path)
    except OSError as exc:
        raise SupervisorError(f"mock robot registry file {path}: cannot write it ({exc.strerror or exc})") from None
    return path


def unregister_socket(pty: str) -> None:
    """Remove the registry file of ``pty`` if it is ours (missing is fine)."""
    path = registry_file(pty)
    try:
        entry = json.loads(path.read_text())
        if entry.get("pid") == os.getpid():
            path.unlink()
    except (OSError, ValueError):
        pass


def lookup(pty: str) -> str:
    """The supervisor socket of the server serving ``pty`` (SupervisorError if none)."""
    path = registry_file(pty)
    try:
        entry = json.loads(path.read_text())
        sock, pid = str(entry["socket"]), int(entry["pid"])
    except FileNotFoundError:
        raise SupervisorError(
            f"no mock robot server registered for {pty!r} (no {path}); is `khepera mock serve` running?"
        ) from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SupervisorError(f"unreadable mock robot registry file {path}: {exc}") from None
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        raise SupervisorError(f"stale registry file {path}: server pid {pid} is gone") from None
    except PermissionError:
        pass
    return sock


# -- socket server and client ---------------------------------------------------------------------------


class SupervisorServer:
    """Serves a :class:`Supervisor` on a Unix socket (JSON lines), in daemon threads."""

    def __init__(self, supervisor: Supervisor, path: str) -> None:
        self.supervisor = supervisor
        self.path = path
        if len(os.fsencode(path)) >= 104:
            raise SupervisorError(f"supervisor socket path too long for a Unix socket: {path!r}")
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            try:
                os.unlink(path)
            except FileNotFoundError:
                pass
            self._sock.bind(path)
            self._sock.listen(8)
        except OSError as exc:
            self._sock.close()
            raise SupervisorError(f"supervisor socket {path}: cannot listen there ({exc.strerror or exc})") from None
        self._closed = threading.Event()
        self._thread = threading.Thread(target=self._accept_loop, name="mock-supervisor", daemon=True)
        self._thread.start()

    def _accept_loop(self) -> None:
        while not self._closed.is_set():
            try:
                conn, _ = self._sock.accept()
            except OSError:
                return
            threading.Thread(target=self._serve, args=(conn,), name="mock-supervisor-conn", daemon=True).start()

    def _answer(self, line: bytes) -> dict:
        try:
            request = json.loads(line)
            rid = request.get("id")
        except (ValueError, AttributeError):
            return {"id": None, "error": "supervisor: request is not a JSON object"}
        method = request.get("method")
        if method not in METHODS:
            return {"id": rid, "error": f"supervisor: unknown method {method!r}; known: {', '.join(METHODS)}"}
        args, kwargs = request.get("args", []), request.get("kwargs", {})
        if not isinstance(args, list) or not isinstance(kwargs, dict):
            return {"id": rid, "error": "supervisor: args must be a list and kwargs an object"}
        try:
            return {"id": rid, "result": getattr(self.supervisor, method)(*args, **kwargs)}
        except TypeError as exc:
            return {"id": rid, "error": f"supervisor: bad arguments for {method}: {exc}"}
        except MockRobotError as exc:
            return {"id": rid, "error": str(exc)}

    def _serve(self, conn: socket.socket) -> None:
        with conn, conn.makefile("rwb") as stream:
            for line in stream:
                if not line.strip():
                    continue
                reply = self._answer(line)
                try:
                    stream.write(json.dumps(reply).encode() + b"\n")
                    stream.flush()
                except (OSError, ValueError):
                    return

    def close(self) -> None:
        """Stop serving and remove the socket file."""
        self._closed.set()
        try:
            self._sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self._sock.close()
        self._thread.join(timeout=2.0)
        try:
            os.unlink(self.path)
        except FileNotFoundError:
            pass


class SupervisorClient:
    """The supervisor methods over a server's Unix socket (thread-safe; use as a context manager)."""

    def __init__(self, path: str, timeout: float = 5.0) -> None:
        self.path = path
        self._lock = threading.Lock()
        self._next_id = 0
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self._sock.settimeout(timeout)
        try:
            self._sock.connect(path)
        except OSError as exc:
            self._sock.close()
            raise SupervisorError(f"cannot connect to the mock supervisor at {path!r}: {exc}") from None
        self._stream = self._sock.makefile("rwb")

    def _call(self, method: str, *args: Any, **kwargs: Any) -> Any:
        with self._lock:
            self._next_id += 1
            request = {"id": self._next_id, "method": method, "args": list(args), "kwargs": kwargs}
            try:
                self._stream.write(json.dumps(request).encode() + b"\n")
                self._stream.flush()
                line = self._stream.readline()
            except (OSError, ValueError) as exc:
                raise SupervisorError(f"mock supervisor at {self.path!r}: {exc}") from None
            if not line:
                raise SupervisorError(f"mock supervisor at {self.path!r} closed the connection")
            reply = json.loads(line)
            if reply.get("id") != self._next_id:
                raise SupervisorError(f"mock supervisor at {self.path!r} answered out of order")
            if "error" in reply:
                raise SupervisorError(reply["error"])
            return reply.get("result")

    def place_robot(self, x: float, y: float, heading: float) -> None:
        """Put the robot at (x, y) mm with this heading (degrees CCW from +x)."""
        self._call("place_robot", x, y, heading)

    def place_object(self, x: float, y: float) -> None:
        """Put the cylinder on the floor at (x, y) mm."""
        self._call("place_object", x, y)

    def remove_object(self) -> None:
        """Take the cylinder off the arena."""
        self._call("remove_object")

    def pose(self) -> dict:
        """True pose ``{"x", "y", "heading"}``."""
        return self._call("pose")

    def object_state(self) -> dict:
        """The cylinder: ``{"x", "y", "state"}``."""
        return self._call("object_state")

    def events(self, since: int = 0) -> list[dict]:
        """Events from index ``since`` on."""
        return self._call("events", since)

    def time(self) -> float:
        """Robot seconds."""
        return self._call("time")

    def world(self) -> dict:
        """Arena, robot, object and gripper geometry."""
        return self._call("world")

    def close(self) -> None:
        """Close the connection."""
        try:
            self._stream.close()
        finally:
            self._sock.close()

    def __enter__(self) -> "SupervisorClient":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def connect(port: Any, timeout: float = 5.0) -> Any:
    """The supervisor of a mock robot given its port.

    ``port`` may be: an in-process mock port object (its ``supervisor``); a ``mock://`` URL of an
    open in-process port (the most recently opened one with that URL); the path of a Unix socket;
    or the pty path of a ``khepera mock serve`` (found through the registry).
    """
    if not isinstance(port, (str, os.PathLike)):
        sup = getattr(port, "supervisor", None)
        if sup is None:
            raise SupervisorError(f"{port!r} has no mock supervisor (is it an open mock:// port?)")
        return sup
    text = os.fspath(port)
    if text.lower().startswith("mock://"):
        from mock_robot.urlhandler.protocol_mock import open_ports

        ports = open_ports(text)
        if not ports:
            raise SupervisorError(f"no open in-process port with URL {text!r}; open it first")
        return ports[-1].supervisor
    try:
        is_socket = stat.S_ISSOCK(os.stat(text).st_mode)
    except OSError:
        is_socket = False
    return SupervisorClient(text if is_socket else lookup(text), timeout=timeout)
