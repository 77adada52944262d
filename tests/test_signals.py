"""SIGTERM and SIGHUP leave through the normal exit path; a signal ignored at start (nohup) stays ignored."""

import signal
import subprocess
import sys

CHILD = """
import atexit, signal, sys, time
from pipeline.signals import exit_on_signals
exit_on_signals()
atexit.register(lambda: print("atexit ran", flush=True))
print("hup", signal.getsignal(signal.SIGHUP) is signal.SIG_IGN, flush=True)
time.sleep(30)
"""


def _child(ignore_hup: bool):
    def setup():  # the test runner itself may run under nohup: set the disposition either way
        signal.signal(signal.SIGHUP, signal.SIG_IGN if ignore_hup else signal.SIG_DFL)
    return subprocess.Popen([sys.executable, "-c", CHILD], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=setup)


def test_sigterm_runs_the_exit_path_and_exits_143():
    child = _child(ignore_hup=False)
    assert child.stdout.readline().strip() == "hup False"
    child.send_signal(signal.SIGTERM)
    out, err = child.communicate(timeout=20)
    assert child.returncode == 128 + signal.SIGTERM and "atexit ran" in out
    assert err.strip() == ("interrupted by SIGTERM: workers stopped; the same command again resumes a sampling run "
                           "(sample, refine, the test steps) and redoes any other stage")


def test_a_sighup_ignored_by_nohup_stays_ignored():
    child = _child(ignore_hup=True)
    try:
        assert child.stdout.readline().strip() == "hup True"
        child.send_signal(signal.SIGHUP)
        child.send_signal(signal.SIGTERM)
        child.communicate(timeout=20)
        assert child.returncode == 128 + signal.SIGTERM  # it survived the SIGHUP
    finally:
        child.kill()


HANGING = """
import atexit, multiprocessing, signal, sys, threading, time
import pipeline.signals as signals
signals.GRACE = 1.0
signals.exit_on_signals()
worker = multiprocessing.get_context("spawn").Process(target=time.sleep, args=(300,))
worker.start()
threading.Thread(target=time.sleep, args=(300,)).start()  # not a daemon: the normal exit path waits for it
print(worker.pid, flush=True)
time.sleep(300)
"""


def test_an_exit_path_that_hangs_ends_after_the_grace_with_no_child_left():
    """A process whose exit path waits on something (here a thread that never ends) must still leave after the
    signal, within signals.GRACE (1 s here), with the signal's code, its child processes killed."""
    import os
    import time

    child = subprocess.Popen([sys.executable, "-c", HANGING], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    try:
        worker = int(child.stdout.readline())
        t0 = time.monotonic()
        child.send_signal(signal.SIGTERM)
        _, err = child.communicate(timeout=30)
        assert child.returncode == 128 + signal.SIGTERM and 1.0 <= time.monotonic() - t0 < 20
        assert "still running 1 s after the interruption: worker processes killed, exiting now" in err
        time.sleep(0.5)
        try:  # the worker is gone (or a zombie of init's): signal 0 fails, or /proc says so
            os.kill(worker, 0)
            with open(f"/proc/{worker}/stat") as stat:
                assert stat.read().split()[2] == "Z"
        except (ProcessLookupError, FileNotFoundError):
            pass
    finally:
        child.kill()
