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
