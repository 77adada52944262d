import numpy as np
import pytest

from pipeline.robot.model import load_robot


@pytest.fixture(scope="session")
def robot():
    return load_robot("talos")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def tiny_params(repo_params: str) -> str:
    """params.yaml shrunk to a preset that runs the whole chain in well under a minute."""
    replacements = {
        "resolution: [37, 31]": "resolution: [3, 3]",
        "yaw_resolution: 33": "yaw_resolution: 2",
        "  budget: 512\n  seed: 0\n  chunk_size: 32\n": "  budget: 48\n  seed: 0\n  chunk_size: 8\n",
        "  budget: 512              # new f evaluations chosen by the tree": "  budget: 24",
        "  batch: 16 ": "  batch: 8 ",
        "  test_budget: 400 ": "  test_budget: 24 ",
        "  curve_points: 4": "  curve_points: 2",
        "  initial_rest: 1.2 ": "  initial_rest: 0.4 ",
        "  final_rest: 1.2 ": "  final_rest: 0.4 ",
        "  duration: 10.0           # s per walk (500 QPs)": "  duration: 0.4",
    }
    for old, new in replacements.items():
        assert old in repo_params, old
        repo_params = repo_params.replace(old, new)
    return repo_params


def interrupt_leaves_no_process(cmd, cwd, journal, pattern: str, signum: int) -> int:
    """Start ``cmd`` in a session of its own, wait until ``journal`` holds a ``pattern`` file (its workers are busy),
    send ``signum`` to the command only (not its workers), and return its exit code after checking that no process
    of the session is left 5 s later (#20: no orphaned workers) and that it left by its normal exit path, not by
    the grace watchdog of pipeline.signals (whose line names the workers it had to kill)."""
    import os
    import signal
    import subprocess
    import tempfile
    import time

    # the command gets SIGINT's default disposition, as from a terminal: a suite started as a background job of a
    # non-interactive shell runs with SIGINT ignored, which its children inherit (and Python then keeps ignoring)
    err = tempfile.TemporaryFile(mode="w+")
    proc = subprocess.Popen(cmd, cwd=cwd, env={**os.environ, "PYTHONPATH": str(cwd)}, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
                            stdout=subprocess.DEVNULL, stderr=err)
    try:
        deadline = time.time() + 240
        while time.time() < deadline and not list(journal.glob(pattern)):
            time.sleep(0.05)
        members = subprocess.run(["pgrep", "-s", str(proc.pid)], capture_output=True, text=True).stdout.split()
        assert len(members) >= 3, f"the command and its workers must be running, found {members}"
        os.kill(proc.pid, signum)
        code = proc.wait(timeout=30)
        time.sleep(5)
        left = subprocess.run(["pgrep", "-s", str(proc.pid)], capture_output=True, text=True).stdout.split()
        assert not left, f"processes left after {signal_name(signum)}: {left}"
        err.seek(0)
        said = err.read()
        assert f"interrupted by {signal_name(signum)}" in said  # the handler of pipeline.signals ran
        assert "after the interruption" not in said, "the exit path hung: the grace watchdog ended it"
        return code
    finally:
        try:
            os.killpg(proc.pid, 9)
        except ProcessLookupError:
            pass


def signal_name(signum: int) -> str:
    import signal

    return signal.Signals(signum).name


def edit_sealed(path, mode: str = "a"):
    """Open a sealed file for a deliberate edit (a file of another version or layout) and seal it again after, as
    the writer of that file would have: the readers then see the edit, not a damaged seal."""
    import contextlib

    import h5py

    from pipeline.storage import seal_file

    @contextlib.contextmanager
    def edit():
        with h5py.File(path, mode) as f:
            yield f
        seal_file(path)

    return edit()
