"""Leave on SIGTERM and SIGHUP the way Ctrl-C leaves (standard library only).

By default SIGTERM kills the process at once: worker pools never shut down (loky workers were left computing) and
nothing of the normal exit path runs. :func:`exit_on_signals` turns both signals into ``SystemExit(128 + signal)``
after one line on stderr, so ``finally`` blocks and ``atexit`` hooks (the pools' shutdown) run; the journals are
then as after any interruption. A signal the process was started with ignored (``nohup`` ignores SIGHUP) stays
ignored.

An interrupted process that has not left :data:`GRACE` seconds later (its exit path waiting on something, as a
pool's shutdown waiting for work nobody will read) kills its child processes and exits at once, with the same
code (:func:`exit_soon`): a stopped command never hangs and leaves no worker behind. The journals are written a
file at a time, atomically, so that exit loses only the work in flight, as any interruption.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import threading
import time

GRACE = 10.0
"""s an interrupted process has to leave the normal way before it kills its children and exits at once."""


def _stop(signum: int, frame) -> None:
    print(f"interrupted by {signal.Signals(signum).name}: workers stopped; the same command again resumes a "
          "sampling run (sample, refine, the test steps) and redoes any other stage",
          file=sys.stderr, flush=True)
    exit_soon(128 + signum)


def exit_soon(code: int, grace: float | None = None) -> None:
    """``sys.exit(code)``, after starting a daemon thread that, if the process is still alive ``grace`` seconds
    later (default :data:`GRACE`), kills its child processes (SIGKILL) and ends the process with ``os._exit(code)``.
    """
    threading.Thread(target=_exit_later, args=(code, GRACE if grace is None else grace), daemon=True,
                     name="exit-after-grace").start()
    sys.exit(code)


def _exit_later(code: int, grace: float) -> None:
    time.sleep(grace)
    print(f"still running {grace:g} s after the interruption: worker processes killed, exiting now",
          file=sys.stderr, flush=True)
    for child in multiprocessing.active_children():
        with contextlib.suppress(Exception):
            child.kill()
    os._exit(code)


def exit_on_signals(signals: tuple[int, ...] = (signal.SIGTERM, signal.SIGHUP)) -> None:
    """Install the handler for each of ``signals`` whose disposition is the default (not one ignored or set)."""
    for signum in signals:
        if signal.getsignal(signum) is signal.SIG_DFL:
            signal.signal(signum, _stop)
