"""SIGTERM and SIGHUP leave through the normal exit path; a signal ignored at start (nohup) stays ignored."""

import contextlib
import signal
import subprocess
import sys

import pytest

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
import sys, threading, time
from joblib.externals.loky import ProcessPoolExecutor
import pipeline.signals as signals
signals.GRACE = float(sys.argv[1])
signals.exit_on_signals()
pool = ProcessPoolExecutor(max_workers=1)
pool.submit(time.sleep, 300)  # a loky worker computing a chunk nobody will read
while not pool._processes:
    time.sleep(0.01)
threading.Thread(target=time.sleep, args=(300,)).start()  # not a daemon: the normal exit path waits for it
print(*[p.pid for p in pool._processes.values()], flush=True)
time.sleep(300)
"""


def _kill_all(child: subprocess.Popen, workers: list[int]) -> None:
    """The test's own clean-up, whatever happened: the child and its workers killed."""
    import os

    child.kill()
    for pid in workers:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)


def _gone(pid: int) -> bool:
    """Whether process ``pid`` has ended (gone, or a zombie not yet reaped by init)."""
    import os

    try:
        os.kill(pid, 0)
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] == "Z"
    except (ProcessLookupError, FileNotFoundError):
        return True


@pytest.mark.parametrize("signals_sent, grace", [(1, 1.0), (2, 60.0)])
def test_an_exit_path_that_hangs_ends_with_no_child_left(signals_sent, grace):
    """A process whose exit path waits on something (a thread that never ends) still leaves after the signal, with
    the signal's code and its loky worker killed: after signals.GRACE (1 s here), or at once on a second signal
    (the grace then 60 s)."""
    import time

    child = subprocess.Popen([sys.executable, "-c", HANGING, str(grace)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    workers = []
    try:
        workers = [int(pid) for pid in child.stdout.readline().split()]
        assert workers
        t0 = time.monotonic()
        child.send_signal(signal.SIGTERM)
        if signals_sent == 2:
            assert child.stderr.readline().startswith("interrupted by SIGTERM")  # the first one handled
            child.send_signal(signal.SIGTERM)
        _, err = child.communicate(timeout=30)
        elapsed = time.monotonic() - t0
        assert child.returncode == 128 + signal.SIGTERM
        if signals_sent == 1:
            assert 1.0 <= elapsed < 20
            assert "still running 1 s after the interruption: worker processes killed, exiting now" in err
        else:
            assert elapsed < 20 and "still running" not in err
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and not all(_gone(pid) for pid in workers):
            time.sleep(0.05)
        assert all(_gone(pid) for pid in workers)
    finally:
        _kill_all(child, workers)


POOLED = """
import time
from pipeline.oracle.parallel import _pool
from pipeline.signals import run_main

def main():
    pool = _pool(1)
    pool.submit(time.sleep, 300)  # a chunk nobody will read
    while not pool._processes:
        time.sleep(0.01)
    print(*[p.pid for p in pool._processes.values()], flush=True)
    time.sleep(300)

run_main(main)
"""


def test_run_main_kills_the_pools_before_the_interpreter_exits():
    """The normal exit path itself (not the watchdog) kills a pool's busy worker: loky's own exit hook would wait
    for its chunk."""

    child = subprocess.Popen([sys.executable, "-c", POOLED], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    workers = []
    try:
        workers = [int(pid) for pid in child.stdout.readline().split()]
        child.send_signal(signal.SIGTERM)
        _, err = child.communicate(timeout=30)
        assert child.returncode == 128 + signal.SIGTERM and "after the interruption" not in err
        assert all(_gone(pid) for pid in workers)
    finally:
        _kill_all(child, workers)


def test_importing_the_pools_installs_no_handler():
    """Only a command's main (run_main, exit_on_signals) takes the signals over: a library user's do not change."""
    code = ("import signal, pipeline.oracle.parallel, pipeline.sampling.uniform\n"
            "print(signal.getsignal(signal.SIGTERM) is signal.SIG_DFL,"
            " signal.getsignal(signal.SIGINT) is signal.default_int_handler, signal.set_wakeup_fd(-1))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert out.stdout.split() == ["True", "True", "-1"], out.stderr


def test_an_event_loops_wakeup_fd_is_left_to_it():
    """exit_on_signals takes the interpreter's wakeup fd only when nobody holds it: another's is given back."""
    code = ("import os, signal\nr, w = os.pipe()\nos.set_blocking(w, False)\nsignal.set_wakeup_fd(w)\n"
            "from pipeline.signals import exit_on_signals\nexit_on_signals()\nprint(signal.set_wakeup_fd(-1) == w)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "True", out.stderr
