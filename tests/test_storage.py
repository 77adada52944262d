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
