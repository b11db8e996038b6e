"""The live flight log written by a forked process beside the flight (``uavguide sim``).

Encoding the live log (:class:`uavguide.log.mcap_log.LiveFlightLog`: a JSON text per row,
the MCAP records, lz4) costs about as much as the flight itself (measured on
``seed000_sinusoid``, JSBSim, 300 s: 2.1 s of flight, 2.1 s more with the live log), on one
core, while the other core waits.  :class:`ForkedLiveLog` has the same methods as a
``LiveFlightLog`` sink; it forks a writer process before the flight that holds the real
``LiveFlightLog`` and sends it the calls through a pipe (the rows pickled in batches of at
most :data:`BATCH_STEPS` steps or :data:`BATCH_S` seconds of wall-clock time).  A batch goes
straight into the pipe (widened to :data:`PIPE_BYTES` where the system allows) when nothing is
ahead of it; what the pipe cannot take waits in a queue of at most :data:`MAX_QUEUED_BYTES`
for a sender thread, so the flight never waits for the writer unless the writer falls that
far behind (about 90,000 steps of a JSBSim flight: more than the 300 s flights take).  (A
sender thread alone delivered the rows late: each batch waited for the flight's thread to let
go of the interpreter, so the writer received most of a 300 s flight after it had ended, and
``uavguide sim`` waited about 0.5 s for it.)  The writer, whenever it has read everything
sent, encodes the steps it holds (:meth:`uavguide.log.mcap_log.LiveFlightLog.encode_ahead`)
rather than waiting for the flush interval.  The file is the same: the same calls reach the
same class.

How each way of ending is honest:

* a flight that ends: :meth:`finish` asks the writer to finish the log in place and returns
  its answer (False: the caller writes the complete log whole, as with a ``LiveFlightLog``);
* the parent killed (``kill -9``, a crash): the writer reads end-of-file, writes the rows it
  has received and closes the file without a footer: a cut log that ``recover=True`` reads,
  as before (what was still queued in the parent is lost: at most :data:`MAX_QUEUED_BYTES`);
* the writer dead, or its disk failing: the parent notices at its next send (a broken pipe)
  or from the writer's report, says so once through ``on_failure`` and flies on; the caller
  writes the complete log whole at the end;
* Ctrl-C in the parent: it only ever lands in the flight's thread, which writes a batch into
  the pipe only where the pipe has room for all of it (else it queues it whole); the sender
  thread writes each queued message whole, so nothing is half-sent.

The writer ignores SIGINT and SIGTERM (they stop the flight in the parent, which then still
wants its log) and keeps no file descriptor of the parent's but its own pipes, so it never
holds another child's pipe open.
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
from typing import Any, Callable

from uavguide.plot_pool import _HEADER, _read_msg, _write_msg, reap_child

#: steps batched per message, and the longest a step waits in the parent (wall-clock s)
BATCH_STEPS = 128
BATCH_S = 0.05
REPLY_TIMEOUT_S = 120.0
#: the writer, caught up with the pipe, encodes the steps it holds once there are this many
ENCODE_AHEAD_STEPS = 512
#: the most pickled calls waiting in the parent for the pipe (bytes); beyond it the flight waits
MAX_QUEUED_BYTES = 64 * 1024 * 1024


#: the calls pipe's buffer, where the system lets it be set (Linux: F_SETPIPE_SZ; 64 kB otherwise)
PIPE_BYTES = 1 << 20


_PAGE = 4096                        # a pipe's buffer is a ring of pages (Linux, the BSDs)


def _widen_pipe(fd: int) -> int:
    """Give the pipe ``PIPE_BYTES`` of buffer where the system allows (Linux: F_SETPIPE_SZ);
    returns its size as the system reports it (F_GETPIPE_SZ), else 0: unknown, and then
    nothing is written to it from the flight's thread."""
    import fcntl

    try:
        fcntl.fcntl(fd, getattr(fcntl, "F_SETPIPE_SZ"), PIPE_BYTES)
    except (AttributeError, OSError):
        pass
    try:
        return int(fcntl.fcntl(fd, getattr(fcntl, "F_GETPIPE_SZ")))
    except (AttributeError, OSError):
        return 0


def _pipe_room(fd: int, size: int) -> int:
    """Bytes that surely go into the pipe in one write, whole: its size less what is unread
    (FIONREAD), counted in whole pages, less two pages for the partly used ones at each end."""
    if size <= 0:
        return 0
    import fcntl
    import termios

    try:
        unread = struct.unpack("i", fcntl.ioctl(fd, termios.FIONREAD, b"\0\0\0\0"))[0]
    except (AttributeError, OSError, TypeError, struct.error):
        return 0
    return max(0, (size // _PAGE - (unread + _PAGE - 1) // _PAGE - 2) * _PAGE)


# the framing of the pipes (a length, then a pickle) is the plot renderers' own: one copy
_send = _write_msg
_receive = _read_msg


def _close_other_fds(keep: tuple[int, ...]) -> None:    # pragma: no cover - in the child
    """Close every descriptor above stderr but ``keep`` (the parent's pipes to other children
    among them: a child must not hold them open)."""
    try:
        top = os.sysconf("SC_OPEN_MAX")
    except (ValueError, OSError):
        top = 4096
    low = 3
    for fd in sorted(keep):
        os.closerange(low, fd)
        low = fd + 1
    os.closerange(low, min(top, 1 << 16))


def _writer(path: str, options: dict[str, Any], calls_fd: int, replies_fd: int) -> None:  # pragma: no cover
    """The writer process: a LiveFlightLog fed by the parent's calls until end of file."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    from uavguide.log.mcap_log import LiveFlightLog

    # the writer only encodes the rows it is sent and lets them go (no reference cycles): the
    # collector would only walk the imported modules' objects again and again
    gc.freeze()
    gc.disable()

    def failed(reason: str) -> None:
        try:
            _send(replies_fd, ("failed", reason))
        except OSError:
            pass

    live = LiveFlightLog(path, on_failure=failed, **options)
    while True:
        if not select.select([calls_fd], [], [], 0)[0]:
            live.encode_ahead(ENCODE_AHEAD_STEPS)   # caught up: encode now, write at the flush
        try:
            name, args = _receive(calls_fd)
        except (EOFError, OSError, pickle.UnpicklingError):
            live.close()                     # the parent has gone: a cut log, as flown so far
            return
        if name == "steps":
            for rows in args[0]:
                live.add_step(rows)
        elif name == "finish":
            _send(replies_fd, ("finished", live.finish(args[0])))
        elif name == "close":
            live.close()
            _send(replies_fd, ("closed", None))
        elif name == "exit":
            live.close()
            return
        else:
            getattr(live, name)(*args)


class ForkedLiveLog:
    """A live-log sink whose writing happens in a forked process (the module docstring).

    Same use as :class:`uavguide.log.mcap_log.LiveFlightLog`; :meth:`create` falls back to a
    ``LiveFlightLog`` in this process where ``os.fork`` is missing or fails."""

    @classmethod
    def create(cls, path, *, on_failure: Callable[[str], None] | None = None, **options: Any):
        if hasattr(os, "fork"):
            try:
                return cls(path, on_failure=on_failure, **options)
            except OSError:
                pass
        from uavguide.log.mcap_log import LiveFlightLog

        return LiveFlightLog(path, on_failure=on_failure, **options)

    def __init__(self, path, *, on_failure: Callable[[str], None] | None = None, **options: Any):
        self.path = os.fspath(path)
        self.on_failure = on_failure
        self.failed: str | None = None
        self._torn = False
        self._batch: list[tuple] = []
        self._last_send = time.perf_counter()
        calls_r, calls_w = os.pipe()
        replies_r, replies_w = os.pipe()
        try:
            pid = os.fork()
        except OSError:
            for fd in (calls_r, calls_w, replies_r, replies_w):
                os.close(fd)
            raise
        if pid == 0:                                    # pragma: no cover - the child
            code = 0
            try:
                _close_other_fds((calls_r, replies_w))
                _writer(self.path, options, calls_r, replies_w)
            except BaseException:
                code = 1
            finally:
                os._exit(code)
        os.close(calls_r)
        os.close(replies_w)
        self._pid: int | None = pid
        self._calls, self._replies = calls_w, replies_r
        self._pipe_bytes = _widen_pipe(calls_w)
        os.set_blocking(calls_w, False)      # written straight from the flight when it has room
        self._queue: deque[bytes] = deque()
        self._queued_bytes = 0
        self._queue_cv = threading.Condition()
        self._sending = False                # the sender thread is writing a message it took
        self._sender_error: str | None = None
        self._stop_sender = False
        self._sender: threading.Thread | None = threading.Thread(
            target=self._send_loop, name="uavguide-live-log-sender", daemon=True)
        self._sender.start()

    # ---- the sink's calls
    def begin(self, meta: dict[str, Any], path_spec: dict[str, Any]) -> None:
        self._call("begin", meta, path_spec)

    def begin_run(self, run: str, channels: dict[str, tuple[str, ...]], geometry_ned_m: list | None = None) -> None:
        self._call("begin_run", run, channels, geometry_ned_m)

    def add_step(self, rows: tuple) -> None:
        batch = self._batch
        batch.append(rows)
        if len(batch) >= BATCH_STEPS or time.perf_counter() - self._last_send >= BATCH_S:
            self._send_steps()

    def end_run(self, status: str, t_s: float) -> None:
        self._call("end_run", status, t_s)

    def flush(self) -> None:
        self._call("flush")

    def row_texts(self, run: str) -> None:
        """The writer's encoded rows stay in the writer: the fallback encodes them again."""
        return None

    def close(self) -> None:
        """The file to be closed once everything sent is written (still without a footer; the
        writer may still be catching up when this returns: :meth:`finish` waits for it, and so
        does dropping this object)."""
        if self._calls is None:
            return
        self._call("close")

    def finish(self, flight) -> bool:
        """The writer finishes the log in place as ``flight``'s complete log (see
        :meth:`uavguide.log.mcap_log.LiveFlightLog.finish`); False: write it whole."""
        if self._torn or self.failed is not None or self._calls is None:
            return False
        self._call("finish", flight)
        ok = self._await("finished")
        self._end()
        return bool(ok)

    def end(self) -> None:
        """Send what is queued, let the writer close its file and exit, and reap it (after
        :meth:`finish`, or instead of it on a flight that failed).  Idempotent."""
        self._end()

    # ---- the pipe
    def _send_steps(self) -> None:
        batch, self._batch = self._batch, []
        self._last_send = time.perf_counter()
        if batch:
            self._write(("steps", (batch,)))

    def _call(self, name: str, *args: Any) -> None:
        self._send_steps()
        self._write((name, args))

    def _write(self, message: tuple) -> None:
        """Send one whole call: straight into the pipe where it has room for all of it and
        nothing is ahead of it, else queued for the sender thread (waiting only when the queue
        is full)."""
        if self._calls is None:
            return
        if self._sender_error is not None:
            self._lost(self._sender_error)
            return
        self._poll()
        if self._calls is None:                   # the writer's report ended it (_lost)
            return
        data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
        data = _HEADER.pack(len(data)) + data
        with self._queue_cv:
            while self._queued_bytes > MAX_QUEUED_BYTES and self._sender_error is None:
                self._queue_cv.wait(0.1)
            if self._sender_error is not None:
                return
            if not self._queue and not self._sending and len(data) <= _pipe_room(self._calls, self._pipe_bytes):
                # nothing ahead of it and room for all of it: into the pipe now (a thread woken
                # for every batch waits for the flight's thread to let go of the interpreter,
                # about 5 ms each: the writer received the rows only after the flight).  Only
                # whole: a part written, then Ctrl-C landing before the rest is queued, would
                # tear the stream
                try:
                    sent = os.write(self._calls, data)
                except BlockingIOError:
                    sent = 0
                except (OSError, TypeError) as exc:       # the writer died (or the pipe was closed)
                    self._sender_error = f"the log writer process ended ({exc})"
                    return
                if sent == len(data):
                    return
                data = data[sent:]                        # (not expected with the room measured)
            self._queue.append(data)
            self._queued_bytes += len(data)
            self._queue_cv.notify_all()

    def _send_loop(self) -> None:
        """The sender thread: the queued calls to the pipe, whole and in order."""
        cv = self._queue_cv
        while True:
            with cv:
                while not self._queue and not self._stop_sender:
                    cv.wait()
                if not self._queue:
                    return                            # stopped, and everything sent
                data = self._queue.popleft()
                self._sending = True
            try:
                view = memoryview(data)
                while view:
                    try:
                        view = view[os.write(self._calls, view):]
                    except BlockingIOError:           # full: wait until the writer reads
                        select.select([], [self._calls], [])
            except (OSError, TypeError, ValueError) as exc:   # the writer died (or the pipe was closed)
                with cv:
                    self._sender_error = f"the log writer process ended ({exc})"
                    self._queue.clear()
                    self._queued_bytes = 0
                    self._sending = False
                    cv.notify_all()
                return
            with cv:
                self._queued_bytes -= len(data)
                self._sending = False
                cv.notify_all()

    def _drain(self) -> None:
        """Wait until the sender thread has written everything queued, and stop it."""
        sender = getattr(self, "_sender", None)
        if sender is None:
            return
        with self._queue_cv:
            self._stop_sender = True
            self._queue_cv.notify_all()
        sender.join(REPLY_TIMEOUT_S)
        if sender.is_alive():             # the writer takes nothing: stop it, the write then fails
            try:
                if self._pid is not None:
                    os.kill(self._pid, signal.SIGKILL)
            except (OSError, TypeError):
                pass
            sender.join()
        self._sender = None

    def _poll(self) -> None:
        """The writer's reports that arrived (a failing disk), without waiting."""
        while self._replies is not None and select.select([self._replies], [], [], 0)[0]:
            try:
                kind, value = _receive(self._replies)
            except (EOFError, OSError, pickle.UnpicklingError):
                self._lost("the log writer process ended")
                return
            self._report(kind, value)

    def _report(self, kind: str, value: Any) -> None:
        if kind == "failed" and self.failed is None:
            self.failed = str(value)
            if self.on_failure is not None:
                self.on_failure(self.failed)

    def _await(self, wanted: str) -> Any:
        deadline = time.monotonic() + REPLY_TIMEOUT_S
        while self._replies is not None:
            if self._sender_error is not None:
                self._lost(self._sender_error)
                return None
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._replies], [], [], left)[0]:
                self._lost("the log writer process did not answer")
                return None
            try:
                kind, value = _receive(self._replies)
            except (EOFError, OSError, pickle.UnpicklingError):
                self._lost("the log writer process ended")
                return None
            if kind == wanted:
                return value
            self._report(kind, value)
        return None

    def _lost(self, reason: str) -> None:
        if self.failed is None:
            self.failed = reason
            if self.on_failure is not None:
                self.on_failure(reason)
        self._end()

    def _end(self) -> None:
        """Send what is queued, close the pipes (the writer closes its file and exits) and
        reap the writer."""
        self._drain()
        for attr in ("_calls", "_replies"):
            fd = getattr(self, attr)
            if fd is not None:
                setattr(self, attr, None)
                try:
                    os.close(fd)
                except OSError:
                    pass
        pid, self._pid = getattr(self, "_pid", None), None
        if pid is None:
            return
        reap_child(pid, 30.0, 0.005)

    def __del__(self) -> None:          # a sink dropped without close: do not leave the writer
        try:
            self._end()
        except Exception:  # noqa: BLE001
            pass
