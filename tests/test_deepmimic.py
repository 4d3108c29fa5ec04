"""DeepMimic clips from pybullet's wheel: every clip loads, facts checked against the raw JSON."""

from __future__ import annotations

import builtins
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motorbase.core.quaternion import rotation_angle
from motorbase.datasets import deepmimic
from motorbase.errors import DatasetError, MissingExtraError

pytest.importorskip("pybullet_data", reason="pybullet (extra motorbase[data]) ships the "
                                            "DeepMimic clips; not installed")

HUMANOID = ["humanoid3d_" + n for n in (
    "backflip", "cartwheel", "crawl", "dance_a", "dance_b", "getup_facedown", "getup_faceup",
    "jump", "kick", "punch", "roll", "run", "spin", "spinkick", "walk")]
WALKER = ["walker/0walk_forward", "walker/turn_left0", "walker/turn_left1",
          "walker/turn_right0", "walker/turn_right1"]


def _raw(name):
    return json.loads((deepmimic.motions_dir() / f"{name}.txt").read_text())


def test_the_21_shipped_clips_are_listed():
    names = deepmimic.clip_names()
    assert names == sorted(HUMANOID + WALKER + ["laikago_walk"])
    assert deepmimic.clip_names("laikago") == ["laikago_walk"]
    assert len(deepmimic.clip_names("humanoid3d")) == 20
    assert list(deepmimic.load_all()) == deepmimic.clip_names("humanoid3d")


@pytest.mark.parametrize("name", HUMANOID + WALKER + ["laikago_walk"])
def test_every_clip_matches_its_raw_json(name):
    raw = _raw(name)
    frames = np.array(raw["Frames"], dtype=float)
    clip = deepmimic.load_clip(name)
    meta = clip.meta
    assert clip.n_steps == len(raw["Frames"])
    assert meta["loop"] == (raw["Loop"] == "wrap") and meta["loop_mode"] == raw["Loop"]
    # time from the frame durations (the last frame's duration is not a step)
    np.testing.assert_allclose(np.diff(clip.t), frames[:-1, 0], rtol=0, atol=1e-12)
    assert clip.t[0] == 0.0 and clip.duration == pytest.approx(frames[:-1, 0].sum())
    # root position in metres is the file's, untouched
    np.testing.assert_array_equal(deepmimic.joint_values(clip, "root_position"), frames[:, 1:4])
    n_quat = 0
    for start, stop, kind in meta["joints"].values():
        values = clip.y[:, start:stop]
        stored = frames[:, 1 + start:1 + stop]
        if kind == "hinge":
            np.testing.assert_array_equal(values, stored)          # rad, as stored
        elif kind == "quaternion":
            n_quat += 1
            np.testing.assert_allclose(np.linalg.norm(values, axis=1), 1.0, atol=1e-12)
            # hemisphere-continuous, and the same rotation as the stored (normalised) one
            assert np.all(np.sum(values[1:] * values[:-1], axis=1) >= 0.0)
            unit = stored / np.linalg.norm(stored, axis=1, keepdims=True)
            assert np.max(rotation_angle(values, unit)) < 1e-6
            assert np.all(np.abs(np.abs(np.sum(values * unit, axis=1)) - 1.0) < 1e-9)
            np.testing.assert_allclose(values[0], unit[0])            # first sign kept
    if meta["skeleton"] == "humanoid3d":
        assert frames.shape[1] == 44 and clip.n_dims == 43 and n_quat == 9
        assert meta["up_axis"] == "y"
        assert 0.05 < np.min(clip.y[:, 1]) and np.max(clip.y[:, 1]) < 1.6   # pelvis height, m
    else:
        assert frames.shape[1] == 20 and clip.n_dims == 19 and n_quat == 1
    assert len(meta["columns"]) == clip.n_dims
    json.dumps(meta)                                                   # JSON metadata


def test_known_facts_of_walk_run_and_getup():
    walk, run = deepmimic.load_clip("humanoid3d_walk"), deepmimic.load_clip("humanoid3d_run")
    assert walk.n_steps == 39 and walk.duration == pytest.approx(38 * 0.033332)
    assert run.n_steps == 25 and run.duration == pytest.approx(24 * 0.033332)
    assert walk.meta["loop"] and run.meta["loop"]
    getup = deepmimic.load_clip("humanoid3d_getup_facedown")
    assert not getup.meta["loop"] and getup.n_steps == 183
    assert getup.y[0, 1] < 0.15 and getup.y[-1, 1] > 0.8         # lying -> standing (m)
    # one walk cycle covers 1.24 m forward (x), a run cycle 2.85 m in 0.8 s
    assert walk.y[-1, 0] - walk.y[0, 0] == pytest.approx(1.2386, abs=1e-3)
    assert (run.y[-1, 0] - run.y[0, 0]) / run.duration == pytest.approx(3.56, abs=0.01)
    # variable frame timing in humanoid3d_roll: no uniform dt
    assert deepmimic.load_clip("humanoid3d_roll").dt is None
    # kick's right hip is stored 0.42 off unit norm: normalised, deviation recorded
    kick = deepmimic.load_clip("humanoid3d_kick")
    assert kick.meta["max_quaternion_norm_deviation"] == pytest.approx(0.417, abs=1e-3)


def _write(tmp_path, data, name="clip.txt"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


def test_load_file_roundtrip_of_a_copied_clip(tmp_path):
    raw = _raw("humanoid3d_run")
    clip = deepmimic.load_file(_write(tmp_path, raw), name="copy")
    assert clip.meta["name"] == "copy"
    np.testing.assert_array_equal(clip.y, deepmimic.load_clip("humanoid3d_run").y)


@pytest.mark.parametrize("mutate, match", [
    (lambda d: "not json {", "JSON does not parse"),
    (lambda d: [1, 2, 3], "JSON object with a \"Frames\""),
    (lambda d: {**d, "Loop": "bounce"}, "Loop"),
    (lambda d: {**d, "Frames": d["Frames"][:1]}, "at least 2 frames"),
    (lambda d: {**d, "Frames": [f[:30] for f in d["Frames"]]}, "frame 0 has 30 numbers"),
    (lambda d: {**d, "Frames": d["Frames"][:3] + [d["Frames"][3][:-1]]}, "frame 3 has 43"),
    (lambda d: {**d, "Frames": [[0.0] + f[1:] for f in d["Frames"]]}, "frame 0 has duration"),
    (lambda d: {**d, "Frames": [f[:4] + [0.0] * 4 + f[8:] for f in d["Frames"]]},
     "root quaternion .* norm 0"),
    (lambda d: {**d, "Frames": [f[:5] + ["x"] + f[6:] for f in d["Frames"]]}, "numbers only"),
])
def test_bad_files_raise_dataset_error(tmp_path, mutate, match):
    raw = _raw("humanoid3d_walk")
    with pytest.raises(DatasetError, match=match):
        deepmimic.load_file(_write(tmp_path, mutate(raw)))


def test_non_finite_values_and_unknown_names(tmp_path):
    text = (deepmimic.motions_dir() / "humanoid3d_walk.txt").read_text()
    raw = json.loads(text)
    raw["Frames"][2][7] = float("nan")
    with pytest.raises(DatasetError, match="frame 2, value 7 is not finite"):
        deepmimic.load_file(_write(tmp_path, json.dumps(raw)))
    with pytest.raises(DatasetError, match="Did you mean humanoid3d_walk"):
        deepmimic.load_clip("humanoid3d_wlak")
    with pytest.raises(DatasetError, match="joints are root_position, root"):
        deepmimic.joint_columns(deepmimic.load_clip("laikago_walk"), "left_knee")
    with pytest.raises(DatasetError, match="unknown skeleton"):
        deepmimic.clip_names("biped")


def test_missing_pybullet_raises_missing_extra(monkeypatch):
    real_import = builtins.__import__

    def fake_import(name, *args, **kwargs):
        if name == "pybullet_data":
            raise ImportError("no pybullet")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake_import)
    with pytest.raises(MissingExtraError, match=r"motorbase\[data\]"):
        deepmimic.motions_dir()


def test_repeat_cycle_plays_a_wrap_clip_as_deepmimic_does():
    walk = deepmimic.load_clip("humanoid3d_walk")
    n = walk.n_steps - 1
    offset = walk.y[-1, :3] - walk.y[0, :3]
    raw = deepmimic.repeat_cycle(walk, 3, remove_drift=False)
    assert raw.n_steps == 3 * n + 1 and raw.duration == pytest.approx(3 * walk.duration)
    assert raw.meta["period_s"] == pytest.approx(walk.duration)
    np.testing.assert_allclose(np.diff(raw.t), np.tile(np.diff(walk.t), 3), atol=1e-12)
    # cycle 2, frame 5: the clip's frame 5 moved by two cycle offsets horizontally (y is up)
    np.testing.assert_allclose(raw.y[2 * n + 5, :3], walk.y[5, :3] + 2 * offset * [1, 0, 1])
    np.testing.assert_allclose(raw.y[-1, :3], walk.y[-1, :3] + 2 * offset * [1, 0, 1])
    # joints repeat (same rotation; signs kept continuous)
    hip = deepmimic.joint_columns(walk, "right_hip")
    np.testing.assert_allclose(np.abs(np.sum(raw.y[n + 7, hip] * walk.y[7, hip])), 1.0)
    assert np.all(np.sum(raw.y[1:, hip] * raw.y[:-1, hip], axis=1) >= 0)
    # drift removed: the root position is periodic, to rounding
    steady = deepmimic.repeat_cycle(walk, 3)
    np.testing.assert_allclose(steady.y[n:2 * n, :3], steady.y[:n, :3], atol=1e-12)
    assert steady.meta["drift_m_per_s"] == pytest.approx(list(offset * [1, 0, 1] / walk.duration))
    with pytest.raises(DatasetError, match="not cyclic"):
        deepmimic.repeat_cycle(deepmimic.load_clip("humanoid3d_kick"), 2)
    with pytest.raises(DatasetError, match="n_cycles"):
        deepmimic.repeat_cycle(walk, 0)


@pytest.mark.parametrize("name", HUMANOID)
def test_joint_vector_maps_back_to_the_quaternions(name):
    from motorbase.core.quaternion import quat_from_rotvec

    clip = deepmimic.load_clip(name)
    joints = ["right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle"]
    vec = deepmimic.joint_vector(clip, joints)
    assert vec.n_dims == 15 and vec.meta["columns"][0] == "root_height"
    np.testing.assert_array_equal(vec.y[:, 0], clip.y[:, 1])                 # y-up: height
    for joint in joints:
        start, stop, kind = vec.meta["joints"][joint]
        if kind == "rotvec":
            q = quat_from_rotvec(vec.y[:, start:stop])
            assert np.max(rotation_angle(q, deepmimic.joint_values(clip, joint))) < 1e-9
            assert np.all(np.linalg.norm(vec.y[:, start:stop], axis=1) <= np.pi + 1e-12)
        else:
            np.testing.assert_array_equal(vec.y[:, start], clip.y[:, deepmimic.joint_columns(
                clip, joint)][:, 0])
    with pytest.raises(DatasetError, match="root position"):
        deepmimic.joint_vector(clip, ["root_position"])


def test_column_names_are_unique_and_follow_the_layout():
    for name in ("humanoid3d_walk", "laikago_walk"):
        columns = deepmimic.load_clip(name).meta["columns"]
        assert len(set(columns)) == len(columns)
        assert columns[:8] == ["root_x", "root_y", "root_z", "root_qw", "root_qx", "root_qy",
                               "root_qz", "chest_qw" if name.startswith("humanoid") else "FR_hip"]


def _random_humanoid_file(rng, n_frames):
    """Frames in the humanoid layout: random durations, quaternions of any sign and norm 0.6-1.4."""
    joints = deepmimic.load_clip("humanoid3d_walk").meta["joints"]
    frames = np.zeros((n_frames, 44))
    frames[:, 0] = rng.uniform(0.005, 0.1, n_frames)
    frames[:, 1:4] = rng.normal(size=(n_frames, 3))
    for start, stop, kind in joints.values():
        if kind == "quaternion":
            q = rng.normal(size=(n_frames, 4))
            q *= rng.uniform(0.6, 1.4, (n_frames, 1)) / np.linalg.norm(q, axis=1, keepdims=True)
            frames[:, 1 + start:1 + stop] = q
        elif kind == "hinge":
            frames[:, 1 + start] = rng.uniform(-3, 3, n_frames)
    return frames


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_frames=st.integers(2, 40),
       loop=st.sampled_from(["wrap", "none"]))
def test_load_file_property_any_valid_frames(tmp_path_factory, seed, n_frames, loop):
    """Any valid humanoid file: unit, continuous, same rotations; time = cumulative durations."""
    from motorbase.core.quaternion import canonicalize

    rng = np.random.default_rng(seed)
    frames = _random_humanoid_file(rng, n_frames)
    path = tmp_path_factory.mktemp("prop") / "random.txt"
    path.write_text(json.dumps({"Loop": loop, "Frames": frames.tolist()}))
    clip = deepmimic.load_file(path)
    assert clip.meta["loop"] == (loop == "wrap")
    np.testing.assert_allclose(clip.t, np.concatenate([[0.0], np.cumsum(frames[:-1, 0])]),
                               rtol=1e-12, atol=1e-12)
    for start, stop, kind in clip.meta["joints"].values():
        stored = frames[:, 1 + start:1 + stop]
        if kind == "quaternion":
            q = clip.y[:, start:stop]
            np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
            assert np.all(np.sum(q[1:] * q[:-1], axis=1) >= 0.0)
            unit = stored / np.linalg.norm(stored, axis=1, keepdims=True)
            np.testing.assert_allclose(canonicalize(q), canonicalize(unit), atol=1e-12)
        else:
            np.testing.assert_array_equal(clip.y[:, start:stop], stored)


def test_helpers_refuse_what_is_not_a_deepmimic_clip():
    from motorbase.core.trajectory import Trajectory

    plain = Trajectory([0.0, 1.0], [[0.0], [1.0]])
    for call in (lambda: deepmimic.joint_columns(plain, "root"),
                 lambda: deepmimic.repeat_cycle("walk", 2),
                 lambda: deepmimic.joint_vector(plain, ["right_hip"])):
        with pytest.raises(DatasetError, match="expected a DeepMimic clip"):
            call()
    with pytest.raises(DatasetError, match="list of joint names"):
        deepmimic.joint_vector(deepmimic.load_clip("humanoid3d_walk"), "right_hip")


def _pybullet_reader():
    """pybullet's own DeepMimic reader, loaded from its file (its package __init__ needs gym)."""
    import importlib.util
    from pathlib import Path

    import pybullet_data

    path = (Path(pybullet_data.__file__).parent.parent / "pybullet_envs" / "deep_mimic" / "env"
            / "motion_capture_data.py")
    if not path.exists():
        pytest.skip(f"pybullet's reader {path} is not installed")
    spec = importlib.util.spec_from_file_location("_pybullet_motion_capture_data", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.MotionCaptureData


@pytest.mark.parametrize("name", ["humanoid3d_walk", "humanoid3d_run", "walker/turn_left0",
                                  "laikago_walk", "humanoid3d_dance_b"])
def test_cycle_time_and_offset_agree_with_pybullets_reader(name):
    reader = _pybullet_reader()()
    reader.Load(str(deepmimic.motions_dir() / f"{name}.txt"))
    clip = deepmimic.load_clip(name)
    assert reader.NumFrames() == clip.n_steps
    # pybullet: cycle time = first frame's duration x (N - 1) (uniform clips)
    assert clip.duration == pytest.approx(reader.getCycleTime(), rel=1e-9)
    if clip.meta["loop"]:
        offset = np.array(reader.computeCycleOffset())
        two = deepmimic.repeat_cycle(clip, 2, remove_drift=False)
        up = "xyz".index(clip.meta["up_axis"])
        horizontal = np.ones(3)
        horizontal[up] = 0.0
        n = clip.n_steps - 1
        np.testing.assert_allclose(two.y[n + 3, :3] - two.y[3, :3], offset * horizontal,
                                   atol=1e-12)
