import h5py
import numpy as np
import pytest

from pipeline.storage import atomic_h5, check_schema, open_h5


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "x.h5"
    with pytest.raises(RuntimeError):
        with atomic_h5(target) as f:
            f["a"] = np.arange(3)
            raise RuntimeError("crash while writing")
    assert list(tmp_path.iterdir()) == []


def test_open_h5_and_check_schema(tmp_path):
    path = tmp_path / "x.h5"
    with atomic_h5(path) as f:
        f.attrs["schema"], f.attrs["schema_version"] = "blink.thing", 2
    with open_h5(path) as f:
        check_schema(f, path, "blink.thing", 2, "thing")
        with pytest.raises(ValueError, match="not a blink other file"):
            check_schema(f, path, "blink.other", 2, "other")
        with pytest.raises(ValueError, match="thing schema version 2, this blink reads 1"):
            check_schema(f, path, "blink.thing", 1, "thing")
    (tmp_path / "broken.h5").write_bytes(b"not hdf5 at all")
    for bad in (tmp_path / "broken.h5", tmp_path / "missing.h5"):
        with pytest.raises(ValueError, match="not a readable HDF5 file"):
            open_h5(bad)
    assert h5py.is_hdf5(path)


def test_f_slice_round_trip_and_refusals(tmp_path):
    import h5py

    from pipeline.oracle.slice_file import FSlice, read_f_slice, write_f_slice

    s = FSlice(np.array([0.0, 0.17]), np.linspace(-0.4, 0.4, 3), np.linspace(0.0, 0.5, 2), np.arange(6.0).reshape(2, 3),
               np.zeros((2, 3), dtype=np.int8), np.ones((2, 3, 7)))
    write_f_slice(tmp_path / "s.h5", s)
    back = read_f_slice(tmp_path / "s.h5")
    for name in ("start", "x_e", "y_e", "f", "limiting", "terms"):
        np.testing.assert_array_equal(getattr(back, name), getattr(s, name))
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f.attrs["schema"] = "something.else"
    with pytest.raises(ValueError, match="f slice"):
        read_f_slice(tmp_path / "other.h5")


def test_yaw_slice_round_trip_and_refusals(tmp_path):
    import h5py

    from pipeline.oracle.slice_file import YawSlice, read_yaw_slice, write_yaw_slice

    s = YawSlice(np.array([0.0, 0.17, 0.1]), np.linspace(-0.4, 0.4, 3), np.linspace(0.0, 0.5, 2),
                 np.array([-0.3, 0.3]), np.arange(12.0).reshape(2, 2, 3), np.ones((2, 2, 3), dtype=np.int8), 0.2,
                 np.linspace(-0.8, 0.8, 4), np.arange(12.0).reshape(4, 3), np.zeros((4, 3), dtype=np.int8))
    write_yaw_slice(tmp_path / "y.h5", s)
    back = read_yaw_slice(tmp_path / "y.h5")
    for name in ("start", "x_e", "y_e", "landing_yaws", "f", "limiting", "yaws", "yaw_f", "yaw_limiting"):
        np.testing.assert_array_equal(getattr(back, name), getattr(s, name))
    assert back.yaw_landing_y == 0.2
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f.attrs["schema"] = "blink.f_slice"
        f.attrs["schema_version"] = 1
    with pytest.raises(ValueError, match="yaw slice"):
        read_yaw_slice(tmp_path / "other.h5")


def _samples_file(path):
    from pipeline.sampling.samples_file import ARRAYS, write_samples

    rng = np.random.default_rng(0)
    n = 6
    arrays = {"id": np.arange(n), "x": rng.uniform(-0.4, 0.4, (n, 4)), "f": np.linspace(-31.67, 0.5, n),
              "terms": rng.normal(size=(n, 7)), "margins": rng.normal(size=(n, 7)),
              "ticks": rng.integers(0, 600, (n, 7)).astype(np.int32), "limiting": np.zeros(n, np.int8),
              "ik_residual": np.full(n, 1e-7), "status": np.zeros(n, np.int8),
              "messages": np.array([""] * n, dtype=object)}
    assert set(ARRAYS) <= set(arrays)
    write_samples(path, {"seed": 0, "lower": [-0.45] * 4, "upper": [0.45] * 4}, arrays, n)
    return arrays


def _flip(path, offset):
    data = bytearray(path.read_bytes())
    data[offset] ^= 0xFF
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("name", ["x", "f", "terms", "ticks", "status", "id"])
def test_a_flipped_data_byte_is_an_error_naming_the_dataset(tmp_path, name):
    """#13 item 2: HDF5 stores these small datasets raw; one flipped byte of f turned an infeasible step feasible."""
    from pipeline.sampling.samples_file import read_samples

    path = tmp_path / "s.h5"
    _samples_file(path)
    with h5py.File(path, "r") as f:
        offset = f[name].id.get_offset()
    assert offset is not None  # contiguous raw data: the bytes that no other check would see
    _flip(path, offset + 3)
    with pytest.raises(ValueError, match=f"s.h5: dataset '{name}' does not match its SHA-256"):
        read_samples(path)


def _flips_read_back(good_path, offsets, damaged):
    """For each offset: flip that byte of the file at ``good_path`` into ``damaged`` and read it back. Returns (the
    number refused with a ValueError, the offsets read back as samples other than the good file's)."""
    from pipeline.sampling.samples_file import read_samples

    good = good_path.read_bytes()
    identity, arrays = read_samples(good_path)
    refused, wrong = 0, []
    for offset in offsets:
        data = bytearray(good)
        data[offset] ^= 0xFF
        damaged.write_bytes(bytes(data))
        try:
            other_identity, other = read_samples(damaged)
        except ValueError:
            refused += 1
            continue
        if other_identity != identity or not all(np.array_equal(other[k], arrays[k])
                                                 for k in ("x", "f", "terms", "ticks", "status", "id")):
            wrong.append(offset)
    return refused, wrong


def test_flips_anywhere_never_read_as_other_samples(tmp_path):
    """Every single-byte flip of the file is refused with a ValueError, or is harmless (the padding of the user
    block, or its magic: then read unsealed, the samples unchanged). The offsets are split over two processes."""
    from concurrent.futures import ProcessPoolExecutor

    from pipeline.sampling.samples_file import read_samples

    good_path = tmp_path / "good.h5"
    arrays = _samples_file(good_path)
    _, back = read_samples(good_path)
    for k in ("x", "f", "terms", "ticks", "status", "id"):  # the comparison's reference is the data written
        np.testing.assert_array_equal(back[k], arrays[k])
    offsets = np.arange(good_path.stat().st_size)
    with ProcessPoolExecutor(2) as pool:
        results = list(pool.map(_flips_read_back, [good_path] * 2, [offsets[0::2], offsets[1::2]],
                                [tmp_path / "d0.h5", tmp_path / "d1.h5"]))
    assert [offset for _, wrong in results for offset in wrong] == []
    assert sum(refused for refused, _ in results) > 0


def test_a_full_disk_is_one_line_and_leaves_nothing(tmp_path, monkeypatch):
    """#13 item 7: a full disk while writing gave tracebacks; now one ValueError, no temporary file left."""
    import errno

    import pipeline.storage as storage

    real = storage.h5py.File

    def full(path, mode="r", **kw):
        f = real(path, mode, **kw)
        if mode == "w":
            f.close()
            raise OSError(errno.ENOSPC, "No space left on device")
        return f

    monkeypatch.setattr(storage.h5py, "File", full)
    with pytest.raises(ValueError, match=r"x.h5: cannot write \(No space left on device\)"):
        with atomic_h5(tmp_path / "x.h5") as f:
            f["a"] = np.arange(3)
    assert list(tmp_path.iterdir()) == []
