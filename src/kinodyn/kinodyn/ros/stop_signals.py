# SPDX-License-Identifier: Apache-2.0
"""
SIGINT and SIGTERM: one clean stop of a node process, at any moment, start-up included.

Why not rclpy's own handlers (rclpy 7.1.6, as measured for this project): on SIGTERM they
wake the executor before the context is shut down and nothing wakes it again, so a node with
only services sometimes waits forever; and before ``rclpy.init`` installs them a SIGTERM kills
the process (exit -15).
The nodes therefore call ``rclpy.init(signal_handler_options=SignalHandlerOptions.NO)`` and
use these handlers, installed before rclpy is even imported (:mod:`kinodyn.ros.entry_points`).

Both signals mean the same, and are handled in two phases:

- During start-up (imports, ``rclpy.init``, building the node) a signal is only recorded:
  :func:`kinodyn.ros.node_main.run_node` looks at :func:`received` between the steps and stops
  before spinning. Raising there instead would land anywhere — in an import's weakref
  callback, say, where Python prints the exception and carries on.
- While spinning (inside :func:`interruptible`) the first signal raises KeyboardInterrupt in
  the main thread, the Ctrl-C path of rclpy programs, which run_node turns into a clean
  shutdown and exit code 0. A Python handler runs only when the main thread runs Python code,
  and a waiting executor sits in rcl_wait, inside C: so CPython's C-level handler also writes
  the signal to a wake-up pipe (``signal.set_wakeup_fd``), and a daemon thread that reads it
  calls the waker (``executor.wake``); rcl_wait returns and the handler runs (CPython marks
  the signal pending before it writes the pipe). Signals that follow within ``REPEAT_AFTER``
  seconds (a burst, or SIGINT then SIGTERM from a launcher) are ignored; if the process is
  still spinning after that (an interrupt that something swallowed), the thread signals it
  again.

Once the clean-up has begun (:func:`stopping`) the signals are ignored for good (SIG_IGN), so
it is never cut short and the exit code stays 0.
"""
import contextlib
import os
import select
import signal
import threading
import time
from typing import Callable, Iterator, Optional

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
REPEAT_AFTER = 0.5     # s: while still spinning this long after an interrupt, interrupt again

_installed = False
_received: Optional[int] = None
_raised_at = 0.0
_waker: Optional[Callable[[], None]] = None     # set while interruptible
_stopping = False


def install() -> bool:
    """
    Install the handlers for SIGINT and SIGTERM and start the wake-up thread (idempotent).

    Only the main thread can install signal handlers: from another thread nothing is done and
    the result is False.
    """
    global _installed
    if threading.current_thread() is not threading.main_thread():
        return False
    if _installed:
        return True
    read_fd, write_fd = os.pipe()
    os.set_blocking(write_fd, False)     # a full pipe must never block a signal handler
    signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
    threading.Thread(target=_watch, args=(read_fd,), name='kinodyn-stop-signals',
                     daemon=True).start()
    _installed = True
    for signum in STOP_SIGNALS:          # last: a handler never finds the rest missing
        signal.signal(signum, _handle)
    return True


def received() -> Optional[int]:
    """Tell which stop signal came first (signal.SIGINT or SIGTERM); None if none did."""
    return _received


@contextlib.contextmanager
def interruptible(waker: Callable[[], None]) -> Iterator[None]:
    """
    Let a stop signal raise KeyboardInterrupt inside the block; it calls ``waker()`` first.

    ``waker`` is what wakes the main thread where it waits (``executor.wake``). A signal
    recorded before the block raises on entry.
    """
    global _waker
    _waker = waker
    try:
        if _received is not None:
            raise KeyboardInterrupt
        yield
    finally:
        _waker = None


def stopping() -> None:
    """
    Ignore stop signals from now on: the process is on its way out, with its exit code.

    From the main thread they are then ignored by the kernel (SIG_IGN), which outlasts the
    interpreter's finalization: that resets Python handlers to the default action (exit -15
    on SIGTERM) while DDS may still be tearing down.
    """
    global _stopping
    _stopping = True
    if _installed and threading.current_thread() is threading.main_thread():
        for signum in STOP_SIGNALS:
            signal.signal(signum, signal.SIG_IGN)


def _handle(signum: int, frame) -> None:
    global _received, _raised_at
    if _stopping:
        return
    if _received is None:
        _received = signum
    now = time.monotonic()
    if _waker is not None and now - _raised_at >= REPEAT_AFTER:
        _raised_at = now
        raise KeyboardInterrupt


def _watch(read_fd: int) -> None:
    """Wake the main thread on every signal; signal it again if an interrupt got lost."""
    # The pipe carries the signal numbers. The Python handler, which records them in
    # _received, runs only once the main thread is awake: this thread keeps its own.
    signum = None
    while True:
        pending = signum is not None and not _stopping
        try:
            ready, _, _ = select.select([read_fd], [], [], REPEAT_AFTER if pending else None)
            if ready:
                data = os.read(read_fd, 64)
                if not data:
                    return
                signum = signum or data[0]
        except InterruptedError:
            continue
        except OSError:
            return
        waker = _waker
        if waker is None or _stopping:
            continue
        if ready:
            try:
                waker()
            except Exception:   # noqa: BLE001 - an executor being destroyed: nothing to wake
                pass
        elif time.monotonic() - _raised_at >= REPEAT_AFTER:
            os.kill(os.getpid(), signum)    # still spinning: the interrupt was swallowed
