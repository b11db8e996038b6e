"""Draw a flight's figures in forked processes beside the caller (``uavguide sim``).

The plots are the largest cost of ``uavguide sim`` after the flight itself: importing
matplotlib (about 1 s on a slow machine) and drawing four figures (about 3 s), one after
the other, while the second core sits idle.  A :class:`PlotPool` made before the flight forks
``workers`` renderer processes that import matplotlib while the aircraft flies; after the
flight, :func:`uavguide.outputs.write_flight_outputs` hands them the figures that need no
cross-track error (track, attitude, wind) while it computes the errors itself, then the
errors figure.  The figures are drawn by the same functions (:mod:`uavguide.plots`) on the
same data, so the files are the same as when drawn in the caller.

Why processes made by hand (``os.fork`` and two pipes each) rather than a process pool: a
renderer must end when its parent does, however the parent ends (a ``kill -9`` included).
Each renderer holds only the read end of its job pipe, so the parent's death closes it, the
renderer reads end-of-file and exits.  A renderer ignores SIGINT (Ctrl-C stops the flight in
the parent, which then still wants its plots drawn).

Anything that goes wrong in a renderer (no ``os.fork`` on this system, a renderer that died
or has not answered within ``timeout_s``) makes the figure be drawn in the caller instead:
the pool makes plotting faster, never less reliable.  An ``OSError`` of the renderer (a full
disk) is raised in the caller as it would have been there.
"""

from __future__ import annotations

import gc
import os
import pickle
import select
import signal
import struct
import time
from collections import deque
from pathlib import Path
from typing import Any, Callable, cast

_HEADER = struct.Struct(">Q")      # the length of a pickled message, then the message


def _write_msg(fd: int, obj: Any, timeout_s: float | None = None) -> None:
    """Write one message; with ``timeout_s`` (the fd non-blocking), TimeoutError when the
    reader has not taken it all by then (a renderer that hangs never blocks its parent)."""
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    view = memoryview(_HEADER.pack(len(data)) + data)
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    while view:
        try:
            n = os.write(fd, view)
        except BlockingIOError:
            left = deadline - time.monotonic() if deadline is not None else None
            if left is not None and left <= 0:
                raise TimeoutError("the renderer took no more of its job") from None
            select.select([], [fd], [], left)
            continue
        view = view[n:]


def _read_exact(fd: int, n: int) -> bytes | None:
    parts, got = [], 0
    while got < n:
        chunk = os.read(fd, min(n - got, 1 << 20))
        if not chunk:
            return None                       # end of file: the other side has gone
        parts.append(chunk)
        got += len(chunk)
    return b"".join(parts)


def _read_msg(fd: int) -> Any:
    head = _read_exact(fd, _HEADER.size)
    if head is None:
        raise EOFError
    body = _read_exact(fd, _HEADER.unpack(head)[0])
    if body is None:
        raise EOFError
    return pickle.loads(body)


#: how much lower the renderers' scheduling priority is than the parent's (os.nice)
RENDERER_NICENESS = 5


def _prepare() -> None:                                # pragma: no cover - in a renderer
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    from uavguide import plots

    plots._pyplot()                           # the imports that the flight hides
    import scipy.spatial  # noqa: F401  (the cross-track error's KD-tree: plots.cross_track_of)


def _serve(job_fd: int, result_fd: int) -> None:     # pragma: no cover - runs in the child
    """A renderer's life (the plots imported): say its pid, then draw each job until end of file."""
    from uavguide import plots

    try:
        _write_msg(result_fd, ("hello", os.getpid()))
    except OSError:
        return
    while True:
        try:
            name, args = _read_msg(job_fd)
        except EOFError:
            return
        try:
            reply = ("ok", getattr(plots, name)(*args))
        except BaseException as exc:          # handed back: the caller decides
            reply = ("error", exc)
        try:
            _write_msg(result_fd, reply)
        except (BrokenPipeError, pickle.PicklingError, TypeError):
            return


def _first_renderer(own: tuple[int, int], others: list[tuple[int, int]]) -> None:  # pragma: no cover
    """The parent's one child: import matplotlib once, fork the other renderers from itself
    (they share the imported modules, so the import is paid once), serve, and reap them."""
    # below the flying parent (and its log writer): the imports here only need to be done by the
    # time the flight ends, so on a machine with fewer cores than busy processes they take what
    # the flight leaves; once the parent waits for the plots, the renderers have the machine
    try:
        os.nice(RENDERER_NICENESS)
    except OSError:
        pass
    _prepare()
    # what the imports made lives as long as the process: out of the collector's sight, so that its
    # full collections do not walk matplotlib's and scipy's objects again and again (and the
    # forked renderers do not touch, and so copy, those pages)
    gc.freeze()
    children = []
    for k, ends in enumerate(others):
        try:
            pid = os.fork()
        except OSError:
            pid = -1                             # the parent's jobs to it fail: drawn there
        if pid == 0:
            code = 0
            try:
                for fd in [*own, *(fd for j, e in enumerate(others) if j != k for fd in e)]:
                    os.close(fd)
                _serve(*ends)
            except BaseException:
                code = 1
            finally:
                os._exit(code)
        if pid > 0:
            children.append(pid)
        for fd in ends:
            os.close(fd)
    try:
        _serve(*own)
    finally:
        for pid in children:
            try:
                os.waitpid(pid, 0)
            except OSError:
                pass


class _Renderer:
    def __init__(self, pid: int | None, job_fd: int, result_fd: int, child: bool):
        self.pid, self.job_fd, self.result_fd = pid, job_fd, result_fd
        self.child = child                       # the parent's own child (the others are its grandchildren)
        self.owed: deque[int] = deque()      # tickets sent, not yet answered, oldest first


class PlotPool:
    """``workers`` renderer processes (none where ``os.fork`` is missing); a context manager.

    ``submit(name, *args)`` queues ``uavguide.plots.<name>(*args)`` and returns a ticket;
    ``result(ticket)`` its return value.  Jobs go to renderers in turn, each renderer answers
    its jobs in order; a job whose renderer fails is drawn in the caller."""

    def __init__(self, workers: int = 2, timeout_s: float = 120.0):
        self.timeout_s = timeout_s
        self._renderers: list[_Renderer] = []
        self._jobs: list[tuple[str, tuple, _Renderer | None]] = []
        self._done: dict[int, tuple[str, Any]] = {}
        self._next = 0
        if not hasattr(os, "fork") or workers < 1:
            return
        pipes = []
        for _ in range(workers):
            job_r, job_w = os.pipe()
            res_r, res_w = os.pipe()
            pipes.append((job_r, job_w, res_r, res_w))
        try:
            pid = os.fork()
        except OSError:
            for fds in pipes:
                for fd in fds:
                    os.close(fd)
            return
        if pid == 0:                                  # pragma: no cover - the child
            code = 0
            try:
                for _, job_w, res_r, _ in pipes:
                    os.close(job_w)
                    os.close(res_r)
                _first_renderer((pipes[0][0], pipes[0][3]), [(p[0], p[3]) for p in pipes[1:]])
            except BaseException:
                code = 1
            finally:
                os._exit(code)
        for k, (job_r, job_w, res_r, res_w) in enumerate(pipes):
            os.close(job_r)
            os.close(res_w)
            os.set_blocking(job_w, False)     # jobs are written with a deadline (_write_msg)
            self._renderers.append(_Renderer(pid if k == 0 else None, job_w, res_r, child=k == 0))

    @property
    def workers(self) -> int:
        """Renderers alive (0: every figure is drawn in the caller)."""
        return len(self._renderers)

    def pids(self, timeout_s: float = 30.0) -> list[int | None]:
        """The renderers' process ids (each renderer's first message says it; None: not heard
        from within ``timeout_s``)."""
        deadline = time.monotonic() + timeout_s
        for r in self._renderers:
            while r.pid is None and time.monotonic() < deadline:
                if select.select([r.result_fd], [], [], max(0.0, deadline - time.monotonic()))[0]:
                    try:
                        kind, value = _read_msg(r.result_fd)
                    except (EOFError, OSError, pickle.UnpicklingError):
                        break
                    if kind == "hello":
                        r.pid = int(value)
        return [r.pid for r in self._renderers]

    def __enter__(self) -> "PlotPool":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        # leaving on an error (a bad mission, nothing to draw): stop the renderers at once
        self.close(wait_s=5.0 if exc_type is None else 0.0)

    def submit(self, name: str, *args: Any) -> int:
        ticket = len(self._jobs)
        renderer = None
        if self._renderers:
            renderer = self._renderers[self._next % len(self._renderers)]
            self._next += 1
            try:
                self._send_job(renderer, (name, args))
                renderer.owed.append(ticket)
            except (OSError, EOFError, TimeoutError, pickle.PicklingError, pickle.UnpicklingError, TypeError):
                self._drop(renderer)
                renderer = None
        self._jobs.append((name, args, renderer))
        return ticket

    def _send_job(self, renderer: _Renderer, message: tuple) -> None:
        """Write one job, taking the renderer's replies meanwhile: a renderer blocked on
        writing a large reply (a cross-track array) would otherwise never read its next job
        while this process waits to write it (both pipes full: a deadlock)."""
        data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
        view = memoryview(_HEADER.pack(len(data)) + data)
        deadline = time.monotonic() + self.timeout_s
        while view:
            try:
                view = view[os.write(renderer.job_fd, view):]
                continue
            except BlockingIOError:
                pass
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("the renderer took no more of its job")
            readable, _, _ = select.select([renderer.result_fd], [renderer.job_fd], [], left)
            if readable:
                self._take(renderer, _read_msg(renderer.result_fd))

    def _take(self, renderer: _Renderer, reply: tuple) -> None:
        """A message from a renderer: its pid, or the reply to its oldest job."""
        if reply[0] == "hello":
            renderer.pid = int(reply[1])
        else:
            self._done[renderer.owed.popleft()] = reply

    def result(self, ticket: int) -> Any:
        """The job's return value (its exception raised here)."""
        while ticket not in self._done:
            name, args, renderer = self._jobs[ticket]
            if renderer is None:
                self._done[ticket] = self._run_here(name, args)
                break
            reply = self._receive(renderer)
            if reply is None:                       # died or silent: its jobs are drawn here
                self._drop(renderer)
                continue
            self._take(renderer, reply)
        status, value = self._done.pop(ticket)
        if status == "error":
            raise value
        return value

    def _receive(self, renderer: _Renderer) -> tuple[str, Any] | None:
        deadline = time.monotonic() + self.timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            ready, _, _ = select.select([renderer.result_fd], [], [], left)
            if ready:
                try:
                    reply = _read_msg(renderer.result_fd)
                except (EOFError, OSError, pickle.UnpicklingError):
                    return None
                if reply[0] == "hello":          # its pid (a grandchild's is known only so)
                    renderer.pid = int(reply[1])
                    continue
                return reply

    @staticmethod
    def _run_here(name: str, args: tuple) -> tuple[str, Any]:
        from uavguide import plots

        try:
            return "ok", getattr(plots, name)(*args)
        except Exception as exc:
            return "error", exc

    def _drop(self, renderer: _Renderer) -> None:
        """Stop one renderer; its unanswered jobs are drawn in the caller."""
        if renderer in self._renderers:
            self._renderers.remove(renderer)
        self._end(renderer, wait_s=0.0)
        for i in renderer.owed:
            name, args, _ = self._jobs[i]
            self._jobs[i] = (name, args, None)
        renderer.owed.clear()

    @staticmethod
    def _close_pipes(renderer: _Renderer) -> None:
        for fd in (renderer.job_fd, renderer.result_fd):
            try:
                os.close(fd)
            except OSError:
                pass

    @staticmethod
    def _end(renderer: _Renderer, wait_s: float) -> None:
        """Close its pipes (it exits at end of file); the parent's own child is waited for up to
        ``wait_s``, then killed, and reaped (it reaps the renderers it forked); a renderer it
        forked is killed at once when ``wait_s`` is 0."""
        PlotPool._close_pipes(renderer)
        if not renderer.child:
            if wait_s <= 0 and renderer.pid is not None:
                try:
                    os.kill(renderer.pid, signal.SIGKILL)
                except OSError:
                    pass
            return
        reap_child(cast(int, renderer.pid), wait_s, 0.01)     # (the parent's own child has its pid)

    def close(self, wait_s: float = 5.0) -> None:
        """End every renderer: all pipes closed first (each renderer exits at end of file),
        then the parent's child waited for up to ``wait_s`` (it reaps the others), killed if
        still there, and reaped."""
        for r in self._renderers:
            self._close_pipes(r)
        for r in self._renderers:
            if r.child:
                r.job_fd = r.result_fd = -1
                self._end(r, wait_s=wait_s)
        self._renderers.clear()


def reap_child(pid: int, wait_s: float, poll_s: float) -> None:
    """Wait up to ``wait_s`` for child process ``pid`` to exit (polling every ``poll_s``), then
    kill it (SIGKILL) and reap it; an OSError (already reaped, not our child) ends the wait."""
    try:
        deadline = time.monotonic() + wait_s
        done, _ = os.waitpid(pid, os.WNOHANG)
        while done == 0 and time.monotonic() < deadline:
            time.sleep(poll_s)
            done, _ = os.waitpid(pid, os.WNOHANG)
        if done == 0:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
    except OSError:
        pass


def draw(pool: PlotPool | None, name: str, *args: Any) -> Callable[[], Path | list[Path] | None]:
    """Start ``uavguide.plots.<name>(*args)`` in ``pool`` (None: here, now); returns a call
    that gives its result."""
    if pool is None:
        from uavguide import plots

        value = getattr(plots, name)(*args)
        return lambda: value
    ticket = pool.submit(name, *args)
    return lambda: pool.result(ticket)
