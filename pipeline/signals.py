"""Leave on SIGTERM and SIGHUP the way Ctrl-C leaves (standard library only).

By default SIGTERM kills the process at once: worker pools never shut down (loky workers were left computing) and
nothing of the normal exit path runs. :func:`exit_on_signals` turns both signals into ``SystemExit(128 + signal)``
after one line on stderr, so ``finally`` blocks and ``atexit`` hooks (the pools' shutdown) run; the journals are
then as after any interruption. A signal the process was started with ignored (``nohup`` ignores SIGHUP) stays
ignored.
"""

from __future__ import annotations

import signal
import sys


def _stop(signum: int, frame) -> None:
    print(f"interrupted by {signal.Signals(signum).name}: workers stopped; the same command again resumes a "
          "sampling run (sample, refine, the test steps) and redoes any other stage",
          file=sys.stderr, flush=True)
    sys.exit(128 + signum)


def exit_on_signals(signals: tuple[int, ...] = (signal.SIGTERM, signal.SIGHUP)) -> None:
    """Install the handler for each of ``signals`` whose disposition is the default (not one ignored or set)."""
    for signum in signals:
        if signal.getsignal(signum) is signal.SIG_DFL:
            signal.signal(signum, _stop)
