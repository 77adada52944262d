import os
import tempfile

import pytest

from pipeline.fileio import json_safe, make_readable, sha256_file


def test_sha256_file_known_vector(tmp_path):
    path = tmp_path / "abc"
    path.write_bytes(b"abc")  # FIPS 180-2 test vector
    assert sha256_file(path) == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"


def test_json_safe_replaces_non_finite_floats():
    assert json_safe({"a": float("nan"), "b": [1.0, float("inf"), (2, -float("inf"))], "c": "x"}) == {
        "a": None, "b": [1.0, None, [2, None]], "c": "x"}


def test_make_readable_applies_the_umask(tmp_path):
    fd, tmp = tempfile.mkstemp(dir=tmp_path)
    os.close(fd)
    old = os.umask(0o027)
    try:
        make_readable(tmp)
    finally:
        os.umask(old)
    assert os.stat(tmp).st_mode & 0o777 == 0o640


def test_set_aside_renames_to_the_first_free_stale_name(tmp_path):
    from pipeline.fileio import set_aside

    a = tmp_path / "x.h5"
    a.write_text("one")
    assert set_aside(a) == tmp_path / "x.h5.stale.1" and not a.exists()
    a.write_text("two")
    (tmp_path / "d").mkdir()
    assert set_aside(a).read_text() == "two" and set_aside(tmp_path / "d") == tmp_path / "d.stale.1"
    assert (tmp_path / "x.h5.stale.1").read_text() == "one" and (tmp_path / "x.h5.stale.2").read_text() == "two"


def test_output_lock_refuses_a_second_writer_naming_its_pid_and_is_taken_over_when_it_dies(tmp_path):
    import signal
    import subprocess
    import sys

    import pytest

    from pipeline.fileio import OutputLockedError, output_lock

    out = tmp_path / "samples.h5"
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from pipeline.fileio import output_lock\n"
        f"with output_lock({str(out)!r}):\n    print('held', flush=True); time.sleep(60)")],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        busy = f"samples.h5 is being written by another process \\(PID {holder.pid}\\)"
        with pytest.raises(OutputLockedError, match=busy):
            with output_lock(out):
                pass
        holder.send_signal(signal.SIGKILL)  # dies holding it: the lock file stays, the kernel's lock does not
        holder.wait()
        assert (tmp_path / "samples.h5.lock").exists()
        with output_lock(out) as lock:
            assert lock.read_text().strip() == str(os.getpid())
        assert not lock.exists()
    finally:
        holder.kill()


def test_output_lock_in_a_folder_that_cannot_be_written_is_one_clear_error(tmp_path):
    import pytest

    from pipeline.fileio import output_lock

    (tmp_path / "file").write_text("not a folder")
    with pytest.raises(ValueError, match="cannot write there"):
        with output_lock(tmp_path / "file" / "x.h5"):
            pass


def test_check_writable_leaves_no_folder_behind(tmp_path):
    """A command checks its output folder before its work; if the work then fails, no empty folder remains (the
    writers make their folders when they write)."""
    from pipeline.fileio import check_writable

    assert check_writable(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "kept").mkdir()
    check_writable(tmp_path / "kept")
    assert (tmp_path / "kept").is_dir()  # an existing folder stays
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="cannot write there"):
        check_writable(tmp_path / "file" / "below")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "kept"]


def test_output_lock_removes_the_folders_it_made_when_nothing_was_written(tmp_path):
    from pipeline.fileio import output_lock

    with output_lock(tmp_path / "a" / "b" / "out.h5"):
        assert (tmp_path / "a" / "b").is_dir()
    assert list(tmp_path.iterdir()) == []  # e.g. `blink refine` without samples: no empty data/ left
    with output_lock(tmp_path / "a" / "b" / "out.h5"):
        (tmp_path / "a" / "b" / "out.h5").write_text("written")
    assert (tmp_path / "a" / "b" / "out.h5").read_text() == "written"
