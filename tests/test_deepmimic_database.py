"""Motion database on DeepMimic clips: random frame-to-frame queries within the derived limits."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motorbase.database import MotionStore, as_search_index, build_index, synthesize
from motorbase.datasets import deepmimic
from motorbase.errors import InfeasibleMovementError, MotorbaseError

pytest.importorskip("pybullet_data", reason="pybullet (extra motorbase[data]) ships the "
                                            "DeepMimic clips")

LEGS = ["right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle"]
DT = 1.0 / 30.0


@pytest.fixture(scope="module")
def database(tmp_path_factory):
    names = [n for n in deepmimic.clip_names("humanoid3d") if n.startswith("humanoid3d_")]
    clips = [deepmimic.joint_vector(deepmimic.load_clip(n), LEGS).resample(DT) for n in names]
    store = MotionStore(tmp_path_factory.mktemp("dm") / "legs.db")
    store.add_clips(clips, names=names)
    build_index(store, dt=DT)
    index = as_search_index(store)
    store.close()
    return index, clips


def test_index_limits_are_the_clips_peaks_times_the_factor(database):
    index, clips = database
    vmax = np.max([np.max(np.abs(c.yd), axis=0) for c in clips], axis=0)
    np.testing.assert_allclose(index.limits.velocity, 1.5 * vmax, rtol=1e-9)
    lo = np.min([c.y.min(axis=0) for c in clips], axis=0)
    hi = np.max([c.y.max(axis=0) for c in clips], axis=0)
    np.testing.assert_allclose(index.limits.lower, lo - 0.1 * (hi - lo), rtol=1e-9, atol=1e-12)


@settings(max_examples=20, deadline=None)
@given(a=st.integers(0, 14), b=st.integers(0, 14), u=st.floats(0, 1), v=st.floats(0, 1))
def test_random_frame_to_frame_queries_are_within_limits_or_refused(database, a, b, u, v):
    index, clips = database
    start = clips[a].y[int(u * (clips[a].n_steps - 1))]
    goal = clips[b].y[int(v * (clips[b].n_steps - 1))]
    try:
        traj, prim, _ = synthesize(index, start, goal)
    except InfeasibleMovementError as exc:
        assert exc.limit in ("velocity", "speed", "acceleration", "jerk", "workspace")
        return
    except MotorbaseError:
        return                                             # refused with a stated reason
    assert index.limits.check(traj).ok
    np.testing.assert_allclose(traj.y[0], start, atol=1e-9)
    np.testing.assert_allclose(traj.y[-1], goal, atol=1e-9)
    assert np.all(np.max(np.abs(traj.yd), axis=0) <= np.asarray(index.limits.velocity) * (1 + 1e-6))
    rollout = prim.rollout(limits=index.limits)
    assert index.limits.check(rollout).ok
