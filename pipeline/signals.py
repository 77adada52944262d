"""Leave on SIGTERM, SIGHUP and Ctrl-C the normal way, promptly, leaving no worker behind (standard library only).

By default SIGTERM kills the process at once: worker pools never shut down (loky workers were left computing) and
nothing of the normal exit path runs. :func:`exit_on_signals` turns SIGTERM, SIGHUP and SIGINT into
``SystemExit(128 + signal)`` after one line on stderr, so ``finally`` blocks run; the journals are then as after
any interruption. A signal the process was started with ignored (``nohup`` ignores SIGHUP) stays ignored.

:func:`run_main` runs a command's main function and then, before the interpreter's own exit path, the callbacks
registered with :func:`before_exit` (the worker pools' shutdown, ``pipeline.oracle.parallel``): loky's exit hook
runs before any ``atexit`` hook and waits for every chunk still queued or running, so the pools must be killed
earlier.

A process still alive :data:`GRACE` seconds after the signal (an exit path waiting on something) kills its child
processes and exits at once with the same code, and so does a second signal: a stopped command never hangs. The
journals are written a file at a time, atomically, so that exit loses only the work in flight.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import select
import signal
import sys
import threading
import time
from collections.abc import Callable

GRACE = 10.0
"""s an interrupted process has to leave the normal way before it kills its children and exits at once."""
_WATCH: dict[str, int] = {}
"""The write end of the pipe the watchdog thread waits on (``"fd"``, also the interpreter's wakeup fd), once
started, and the first signal handled (``"stopping"``)."""
_BEFORE_EXIT: list[Callable[[], None]] = []


def _say(text: str) -> None:
    """One line on stderr, written to the file descriptor itself: a signal handler must not wait for, or re-enter,
    the lock of ``sys.stderr``'s buffer, which the interrupted code may hold."""
    with contextlib.suppress(OSError):
        os.write(2, (text + "\n").encode())


def _stop(signum: int, frame) -> None:
    if "stopping" in _WATCH:  # a second signal, handled before the watchdog saw it: no more waiting
        _kill_children_and_exit(128 + _WATCH["stopping"])  # the first signal's code, as the watchdog's
    _WATCH["stopping"] = signum
    _say(f"interrupted by {signal.Signals(signum).name}: workers stopped; the same command again resumes a "
         "sampling run (sample, refine, the test steps) and redoes any other stage")
    sys.exit(128 + signum)


def _watch(read_fd: int, handled: frozenset[int]) -> None:
    """The watchdog: the interpreter writes each signal's number to the pipe itself, at once, even while the main
    thread is in a long C call (``signal.set_wakeup_fd``); the first handled one starts the grace, a second one
    ends it."""
    first = None
    deadline = None
    while True:
        ready, _, _ = select.select([read_fd], [], [], None if deadline is None else max(0.0, deadline - time.time()))
        if not ready:  # the grace is over
            _say(f"still running {GRACE:g} s after the interruption: worker processes killed, exiting now")
            _kill_children_and_exit(128 + first)
        for signum in os.read(read_fd, 64):
            if signum not in handled:
                continue
            if first is not None:
                _kill_children_and_exit(128 + first)
            first, deadline = signum, time.time() + GRACE


def _kill_children_and_exit(code: int) -> None:
    """SIGKILL to every child process of this one still running (loky's workers among them), then
    ``os._exit(code)``."""
    try:
        for child in multiprocessing.active_children():
            if child.exitcode is None:
                with contextlib.suppress(OSError):
                    os.kill(child.pid, signal.SIGKILL)  # loky's process objects have no kill()
    finally:
        os._exit(code)


def exit_on_signals(signals: tuple[int, ...] = (signal.SIGTERM, signal.SIGHUP, signal.SIGINT)) -> None:
    """Install the handler for each of ``signals`` whose disposition is the default (SIG_DFL, or Python's own
    KeyboardInterrupt for SIGINT; not one ignored or set), and start the watchdog thread (once)."""
    handled = frozenset(signum for signum in signals
                        if signal.getsignal(signum) in (signal.SIG_DFL, signal.default_int_handler, _stop))
    for signum in handled:
        signal.signal(signum, _stop)
    if "fd" not in _WATCH and threading.current_thread() is threading.main_thread():
        read_fd, write_fd = os.pipe()
        os.set_blocking(write_fd, False)
        theirs = signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
        if theirs != -1:  # someone else's wakeup fd (an event loop's): give it back, no watchdog
            signal.set_wakeup_fd(theirs)
            os.close(read_fd)
            os.close(write_fd)
            return
        _WATCH["fd"] = write_fd
        threading.Thread(target=_watch, args=(read_fd, handled), daemon=True, name="exit-after-grace").start()


def before_exit(callback: Callable[[], None]) -> None:
    """Have :func:`run_main` call ``callback()`` when the main function ends, however it ends (last registered
    first; an exception in one does not stop the others)."""
    _BEFORE_EXIT.append(callback)


def run_main(main: Callable[[], None]) -> None:
    """``main()`` with :func:`exit_on_signals` installed, then the :func:`before_exit` callbacks."""
    exit_on_signals()
    try:
        main()
    finally:
        raised = None
        while _BEFORE_EXIT:
            try:
                _BEFORE_EXIT.pop()()
            except BaseException as exc:  # a signal meanwhile (SystemExit) too: the other callbacks still run
                raised = raised or exc
        if raised is not None and isinstance(raised, (SystemExit, KeyboardInterrupt)):
            raise raised
