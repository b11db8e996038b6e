"""Draw a flight's figures in forked processes beside the caller (``uavguide sim``).

The plots are the largest cost of ``uavguide sim`` after the flight itself: importing
matplotlib (about 1 s on a slow machine) and drawing four figures (about 3 s), one after
the other, while the second core sits idle.  A :class:`PlotPool` made before the flight forks
``workers`` renderer processes that import matplotlib and pay its first-figure costs
(:func:`uavguide.plots.warm_up`) while the aircraft flies.  After the flight,
:func:`uavguide.outputs.write_flight_outputs` measures the cross-track error (a closed form, in
milliseconds, for the line, circle, ellipse and sinusoid) and hands the pool every figure at
once, longest first (:data:`uavguide.plots.DRAW_ORDER`); each goes to whichever renderer is
idle first, handed out by the pool's own thread while the caller finishes the log.  A path
that needs the numeric cross-track method has its KD-tree imported by one renderer during the
flight, and that renderer measures the flight (``pin``).  The figures are drawn by the same
functions (:mod:`uavguide.plots`) on the same data, so the files are the same as when drawn in
the caller.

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
import threading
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
    plots.warm_up()                           # and matplotlib's first-figure costs
    # (scipy.spatial, the numeric cross-track method's KD-tree, only for a path that needs it:
    # uavguide sim then pins plots.prepare_cross_track and plots.cross_track_of to one renderer)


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
    def __init__(self, index: int, pid: int | None, job_fd: int, result_fd: int, child: bool):
        self.index = index                   # its place in the pool (what a job's ``pin`` names)
        self.pid, self.job_fd, self.result_fd = pid, job_fd, result_fd
        self.child = child                       # the parent's own child (the others are its grandchildren)
        self.busy: int | None = None             # the ticket it is drawing (None: idle)
        self.since = 0.0                         # when that job was sent (time.monotonic)


class PlotPool:
    """``workers`` renderer processes (none where ``os.fork`` is missing); a context manager.

    ``submit(name, *args)`` queues ``uavguide.plots.<name>(*args)`` and returns a ticket;
    ``result(ticket)`` its return value.  A renderer draws one job at a time: the queued jobs go,
    in the order submitted, to whichever renderer is idle first (so submit the longest first).
    ``pin=k`` keeps a job for renderer ``k`` (its process holds what an earlier job there
    imported), unless that renderer has gone.  A job whose renderer dies, or has not answered
    within ``timeout_s``, is drawn in the caller.

    Jobs are handed out and replies taken by a dispatcher thread, so that the queue moves while
    the caller does something else (``uavguide sim`` waits for its log writer meanwhile).  The
    thread starts only when a job has to wait for a renderer, or at the first :meth:`result`:
    a job submitted to an idle renderer is sent at once, in the caller, so that a pool used
    before the flight (``uavguide sim``: the cross-track method's import) leaves no thread
    running when the log writer is forked."""

    def __init__(self, workers: int = 2, timeout_s: float = 120.0):
        self.timeout_s = timeout_s
        self._renderers: list[_Renderer] = []
        self._jobs: list[tuple[str, tuple, int | None]] = []     # (name, args, pin)
        self._queue: deque[int] = deque()                        # tickets waiting for a renderer
        self._here: set[int] = set()                             # tickets to draw in the caller
        self._done: dict[int, tuple[str, Any]] = {}
        self._cv = threading.Condition()
        self._thread: threading.Thread | None = None
        self._wake: tuple[int, int] | None = None                # the thread's wake-up pipe
        self._closing = False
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
            self._renderers.append(_Renderer(k, pid if k == 0 else None, job_w, res_r, child=k == 0))

    @property
    def workers(self) -> int:
        """Renderers alive (0: every figure is drawn in the caller)."""
        with self._cv:
            return len(self._renderers)

    def pids(self, timeout_s: float = 30.0) -> list[int | None]:
        """The renderers' process ids (each renderer's first message says it; None: not heard
        from within ``timeout_s``)."""
        deadline = time.monotonic() + timeout_s
        with self._cv:
            if self._thread is not None:          # the thread reads the messages: wait for it
                while any(r.pid is None for r in self._renderers) and time.monotonic() < deadline:
                    self._cv.wait(max(0.0, min(0.1, deadline - time.monotonic())))
                return [r.pid for r in self._renderers]
            for r in self._renderers:
                while r.pid is None and time.monotonic() < deadline:
                    if select.select([r.result_fd], [], [], max(0.0, deadline - time.monotonic()))[0]:
                        try:
                            self._take(r, _read_msg(r.result_fd))
                        except (EOFError, OSError, pickle.UnpicklingError):
                            break
            return [r.pid for r in self._renderers]

    def __enter__(self) -> "PlotPool":
        return self

    def __exit__(self, exc_type, *exc) -> None:
        # leaving on an error (a bad mission, nothing to draw): stop the renderers at once
        self.close(wait_s=5.0 if exc_type is None else 0.0)

    def submit(self, name: str, *args: Any, pin: int | None = None) -> int:
        """Queue ``uavguide.plots.<name>(*args)``; returns its ticket (see the class)."""
        with self._cv:
            ticket = len(self._jobs)
            self._jobs.append((name, args, pin))
            if not self._renderers:
                self._here.add(ticket)
                return ticket
            self._queue.append(ticket)
            if self._thread is None:
                self._dispatch()                  # to an idle renderer now, in this thread
                if self._queue:
                    self._start_thread()          # it waits: the thread hands it out
            self._poke()
            return ticket

    def result(self, ticket: int) -> Any:
        """The job's return value (its exception raised here)."""
        with self._cv:
            if ticket not in self._done and ticket not in self._here:
                self._start_thread()
            while ticket not in self._done and ticket not in self._here:
                self._cv.wait(0.5)
            here = ticket in self._here
            self._here.discard(ticket)
        if here:
            name, args, _ = self._jobs[ticket]
            status, value = self._run_here(name, args)
        else:
            with self._cv:
                status, value = self._done.pop(ticket)
        if status == "error":
            raise value
        return value

    # ---- the dispatcher (every method below runs with self._cv held)
    def _start_thread(self) -> None:
        if self._thread is not None or self._closing or not self._renderers:
            return
        self._wake = os.pipe()
        os.set_blocking(self._wake[0], False)
        self._thread = threading.Thread(target=self._loop, name="uavguide-plot-dispatcher", daemon=True)
        self._thread.start()

    def _poke(self) -> None:
        """Wake the thread from its wait (something changed)."""
        if self._wake is not None:
            try:
                os.write(self._wake[1], b"x")
            except OSError:
                pass

    def _loop(self) -> None:
        """The dispatcher thread: hand out queued jobs, take every renderer's messages, give up
        on renderers that died or fell silent, until :meth:`close`."""
        wake_r = cast("tuple[int, int]", self._wake)[0]
        while True:
            with self._cv:
                if self._closing:
                    return
                self._dispatch()
                watched = list(self._renderers)
                busy = [r.since + self.timeout_s for r in watched if r.busy is not None]
            left = max(0.0, min(busy) - time.monotonic()) if busy else None
            try:
                ready = set(select.select([r.result_fd for r in watched] + [wake_r], [], [], left)[0])
            except (OSError, ValueError):         # a pipe closed under it (close): look again
                ready = set()
            with self._cv:
                if self._closing:
                    return
                if wake_r in ready:
                    try:
                        while os.read(wake_r, 4096):
                            pass
                    except OSError:
                        pass
                now = time.monotonic()
                for r in watched:
                    if r not in self._renderers:
                        continue
                    if r.result_fd in ready:
                        try:
                            self._take(r, _read_msg(r.result_fd))
                        except (EOFError, OSError, pickle.UnpicklingError):
                            self._drop(r)                # died: its job is drawn here
                    elif r.busy is not None and now >= r.since + self.timeout_s:
                        self._drop(r)                    # silent too long: given up on
                self._dispatch()
                self._cv.notify_all()

    def _dispatch(self) -> None:
        """Hand queued jobs to idle renderers, oldest first (a pinned job waits for its own
        renderer, or for any once that one has gone); with no renderer left, the caller
        draws what waits."""
        alive = {r.index for r in self._renderers}
        for r in list(self._renderers):
            if r.busy is not None or r not in self._renderers:
                continue
            ticket = next((t for t in self._queue if self._jobs[t][2] in (None, r.index)
                           or self._jobs[t][2] not in alive), None)
            if ticket is None:
                continue
            self._queue.remove(ticket)
            name, args, _ = self._jobs[ticket]
            r.busy, r.since = ticket, time.monotonic()
            try:
                _write_msg(r.job_fd, (name, args), self.timeout_s)   # (an idle renderer reads it)
            except (OSError, EOFError, TimeoutError, pickle.PicklingError, pickle.UnpicklingError, TypeError):
                self._drop(r)
        if not self._renderers and self._queue:
            self._here.update(self._queue)
            self._queue.clear()
            self._cv.notify_all()

    def _take(self, renderer: _Renderer, reply: tuple) -> None:
        """A message from a renderer: its pid, or the reply to the job it was drawing."""
        if reply[0] == "hello":
            renderer.pid = int(reply[1])
        elif renderer.busy is not None:
            self._done[renderer.busy] = reply
            renderer.busy = None
        self._cv.notify_all()

    @staticmethod
    def _run_here(name: str, args: tuple) -> tuple[str, Any]:
        from uavguide import plots

        try:
            return "ok", getattr(plots, name)(*args)
        except Exception as exc:
            return "error", exc

    def _drop(self, renderer: _Renderer) -> None:
        """Stop one renderer; the job it was drawing is drawn in the caller."""
        if renderer in self._renderers:
            self._renderers.remove(renderer)
        self._end(renderer, wait_s=0.0)
        if renderer.busy is not None:
            self._here.add(renderer.busy)
            renderer.busy = None
        self._cv.notify_all()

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
        """Stop the dispatcher, then end every renderer: all pipes closed first (each renderer
        exits at end of file), then the parent's child waited for up to ``wait_s`` (it reaps
        the others), killed if still there, and reaped."""
        with self._cv:
            self._closing = True
            self._poke()
            thread = self._thread
        if thread is not None:
            thread.join(10.0)
        with self._cv:
            for r in self._renderers:
                self._close_pipes(r)
            for r in self._renderers:
                if r.child:
                    r.job_fd = r.result_fd = -1
                    self._end(r, wait_s=wait_s)
            self._renderers.clear()
            if self._wake is not None:
                for fd in self._wake:
                    try:
                        os.close(fd)
                    except OSError:
                        pass
                self._wake = None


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
