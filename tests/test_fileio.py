import os
import tempfile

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
