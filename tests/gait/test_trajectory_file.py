import h5py
import numpy as np
import pytest

from pipeline.gait.trajectory_file import TRAJECTORY_DATASETS, load_trajectory, save_trajectory
from pipeline.gait.walk import walk_step


def test_trajectory_round_trip(tmp_path):
    traj = walk_step([0.0, 0.17, 0.1, 0.2])
    path = save_trajectory(traj, tmp_path / "t.h5", ["a"] * 19)
    back = load_trajectory(path)
    for name in TRAJECTORY_DATASETS:
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    assert back.params == traj.params
    np.testing.assert_array_equal(back.step, traj.step)
    with h5py.File(path) as f:
        assert f["q"].shape == (traj.t.size, 19)


def test_turning_trajectory_round_trip(tmp_path):
    traj = walk_step([0.0, 0.17, 0.1, 0.2, 0.2, 0.3])
    back = load_trajectory(save_trajectory(traj, tmp_path / "t.h5"))
    np.testing.assert_array_equal(back.step, traj.step)
    np.testing.assert_array_equal(back.left_yaw_planned, traj.left_yaw_planned)
    np.testing.assert_array_equal(back.base_yaw, traj.base_yaw)
    np.testing.assert_array_equal(back.q, traj.q)


def test_a_turning_step_without_yaw_round_trips_and_a_flat_step_stays_version_1(tmp_path):
    traj = walk_step([0.0, 0.17, 0.0, 0.2, 0.17, 0.0])  # `blink gait ... --yaw-end 0`
    path = save_trajectory(traj, tmp_path / "t.h5")
    back = load_trajectory(path)
    assert back.step.tolist() == [0.0, 0.17, 0.0, 0.2, 0.17, 0.0] and back.left_yaw_planned is None
    with h5py.File(path) as f:
        assert f.attrs["schema_version"] == 2
    with h5py.File(save_trajectory(walk_step([0.0, 0.17, 0.2, 0.17]), tmp_path / "flat.h5")) as f:
        assert f.attrs["schema_version"] == 1  # readable by blink before turning steps


def test_version_1_files_still_load(tmp_path):
    path = save_trajectory(walk_step([0.0, 0.17, 0.1, 0.2]), tmp_path / "t.h5")
    old = tmp_path / "v1.h5"  # an unsealed copy that says version 1, as blink <= 0.4 wrote them
    with h5py.File(path) as src, h5py.File(old, "w") as dst:
        for name in src:
            src.copy(name, dst)
        dst.attrs.update(src.attrs)
        dst.attrs["schema_version"] = 1
    back = load_trajectory(old)
    assert back.left_yaw_planned is None and back.step.shape == (4,)


def test_foreign_and_broken_files_are_rejected(tmp_path):
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["t"] = np.arange(3)
    with pytest.raises(ValueError, match="not a blink step trajectory"):
        load_trajectory(foreign)
    broken = tmp_path / "broken.h5"
    broken.write_bytes(b"not hdf5 at all")
    with pytest.raises(ValueError, match="not a readable HDF5 file"):
        load_trajectory(broken)
