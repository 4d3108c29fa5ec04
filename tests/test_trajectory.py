"""Trajectory: validation, immutability, derivatives, resampling, files."""

import json

import numpy as np
import pytest

from motorbase import Trajectory
from motorbase.errors import SerializationError, TrajectoryError


def test_derivatives_exact_for_quadratic():
    t = np.linspace(0, 2, 41) ** 1.3  # non-uniform
    y = 3 * t**2 - t + 1
    traj = Trajectory(t, y)
    np.testing.assert_allclose(traj.yd[:, 0], 6 * t - 1, atol=1e-9)
    assert traj.dt is None
    assert traj.y.shape == (41, 1)


def test_immutable(demo3):
    with pytest.raises(AttributeError):
        demo3.t = np.zeros(3)
    with pytest.raises(ValueError):
        demo3.y[0, 0] = 5.0


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_names_index(bad):
    y = np.zeros((10, 2))
    y[3, 1] = bad
    with pytest.raises(TrajectoryError, match=r"index \(3, 1\)"):
        Trajectory(np.arange(10.0), y)


def test_non_increasing_time_names_index():
    t = np.array([0.0, 0.1, 0.2, 0.2, 0.4])
    with pytest.raises(TrajectoryError, match=r"t\[3\]"):
        Trajectory(t, np.zeros(5))


def test_wrong_shapes_and_too_short():
    with pytest.raises(TrajectoryError, match="samples"):
        Trajectory(np.arange(5.0), np.zeros((4, 2)))
    with pytest.raises(TrajectoryError, match="at least 2"):
        Trajectory([0.0], [[1.0]])
    with pytest.raises(TrajectoryError):
        Trajectory(np.arange(5.0), np.zeros((5, 2, 2)))
    with pytest.raises(TrajectoryError, match="strictly increasing"):
        Trajectory(np.zeros(5), np.zeros(5))  # zero duration


def test_resample_keeps_cubic_exactly():
    t = np.linspace(0, 1, 11)
    traj = Trajectory(t, t**3, yd=3 * t**2)
    r = traj.resample(0.01)
    np.testing.assert_allclose(r.y[:, 0], r.t**3, atol=1e-12)
    assert r.dt == pytest.approx(0.01)
    with pytest.raises(TrajectoryError):
        traj.resample(-1.0)


def test_slice(demo3):
    part = demo3.slice(0.25, 0.5)
    assert part.t[0] >= 0.25 and part.t[-1] <= 0.5
    np.testing.assert_array_equal(part.yd, demo3.yd[(demo3.t >= 0.25) & (demo3.t <= 0.5)])
    with pytest.raises(TrajectoryError):
        demo3.slice(5, 6)


def test_npz_round_trip(tmp_path, demo3):
    path = tmp_path / "d.npz"
    demo3.to_npz(path)
    back = Trajectory.from_npz(path)
    assert back == demo3


def test_npz_unknown_version(tmp_path, demo3):
    path = tmp_path / "d.npz"
    header = json.dumps({"format": "motorbase.trajectory", "version": 99, "meta": {}})
    np.savez(path, t=demo3.t, y=demo3.y, header=np.array(header))
    with pytest.raises(SerializationError, match="version 99"):
        Trajectory.from_npz(path)


def test_csv_round_trip(tmp_path, demo3):
    path = tmp_path / "d.csv"
    demo3.to_csv(path)
    back = Trajectory.from_csv(path)
    np.testing.assert_array_equal(back.t, demo3.t)
    np.testing.assert_array_equal(back.y, demo3.y)


def test_csv_ragged(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,y0\n0,1\n1,2,3\n")
    with pytest.raises(TrajectoryError, match="line 3 has 3 columns"):
        Trajectory.from_csv(path)
