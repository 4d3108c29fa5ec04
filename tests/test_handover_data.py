"""Synthetic handover generator (spec §3.6) and the paired motion-capture importer."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motorbase.datasets import handover as ho
from motorbase.errors import DatasetError, ParameterError


def min_jerk(s):
    s = np.clip(s, 0, 1)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


@pytest.fixture(scope="module")
def dataset():
    return ho.make_handover_set(20, ("cup", "box", "pen"), ho.ACTIONS, seed=3)


def test_set_size_labels_and_synthetic_marking(dataset):
    objects = [r.labels["object"] for r in dataset if r.labels["action"] == "handover"]
    assert {o: objects.count(o) for o in set(objects)} == {"cup": 20, "box": 20, "pen": 20}
    assert {r.labels["action"] for r in dataset} == set(ho.ACTIONS)
    for r in dataset[::17]:
        for clip in (r.passer, r.receiver):
            assert clip.meta["synthetic"] is True and "SYNTHETIC" in clip.meta["source"]
        assert r.passer.y.shape[1] == 12 and r.receiver.y.shape[1] == 8
        np.testing.assert_array_equal(r.passer.t, r.receiver.t)
        assert r.passer.dt == pytest.approx(0.01)
    again = ho.make_handover_set(20, ("cup", "box", "pen"), ho.ACTIONS, seed=3)
    assert all(a.passer == b.passer and a.receiver == b.receiver for a, b in zip(dataset, again))


def test_reaction_delay_and_arrival(dataset):
    for r in dataset:
        meta = r.receiver.meta
        if r.labels["action"] != "handover":
            assert meta["onset_s"] is None
            continue
        delay = meta["onset_s"] - meta["passer_start_s"]
        assert 0.2 <= delay <= 0.4 and delay == pytest.approx(meta["delay_s"])
        passer_arrival = meta["passer_start_s"] + meta["passer_duration_s"]
        assert -0.05 <= meta["arrival_s"] - passer_arrival <= 0.1


@pytest.mark.parametrize("obj", ["cup", "box", "pen", "ball"])
def test_noise_free_kinematics(obj):
    rec = ho.make_recording(obj, "handover", rng=np.random.default_rng(1), noise_m=0.0)
    p, r, meta = rec.passer.y, rec.receiver.y, rec.receiver.meta
    spec = ho.OBJECTS[obj]
    t = rec.passer.t
    # passer hand: minimum jerk + carrying arc + breathing sway (4 mm, z only)
    s = min_jerk((t - meta["passer_start_s"]) / meta["passer_duration_s"])
    hand, goal = p[:, 6:9], np.array(rec.passer.meta["passer_goal"])
    straight = hand[0, :2] + np.outer(s, goal[:2] - hand[0, :2])
    np.testing.assert_allclose(hand[:, :2], straight, atol=1e-12)
    # z: the same plus the arc; the sway (|.| <= 4 mm) leaves sway(t) - (1 - s) sway(0)
    z_model = hand[0, 2] + s * (goal[2] - hand[0, 2]) + spec.arc * np.sin(np.pi * s)
    assert np.abs(hand[:, 2] - z_model).max() < 0.0081
    np.testing.assert_allclose(goal, meta["handover_point"])
    np.testing.assert_allclose(p[:, 9:12] - hand, np.broadcast_to(spec.marker_offset, hand.shape))
    # receiver: rest until the onset, at the hand-over point + grasp offset at the end
    before = t < meta["onset_s"]
    np.testing.assert_allclose(r[before, :3], np.broadcast_to(ho.RECEIVER_REST_HAND,
                                                              (before.sum(), 3)), atol=1e-12)
    np.testing.assert_allclose(r[-1, :3], goal + spec.grasp_offset, atol=1e-9)
    assert r[-1, 6] == pytest.approx(spec.width, abs=1e-9)
    assert r[-1, 7] == pytest.approx(spec.roll, abs=1e-9)
    at_arrival = np.argmin(np.abs(t - meta["arrival_s"]))
    assert r[at_arrival, 6] == pytest.approx(spec.aperture, abs=2e-3)  # pre-shaped
    # both arms keep their link lengths where the hand is reachable
    for shoulder, elbow, hand_ in ((p[:, :3], p[:, 3:6], hand), (np.zeros(3), r[:, 3:6], r[:, :3])):
        reach = np.linalg.norm(hand_ - shoulder, axis=-1) < 0.99 * (ho.UPPER_ARM + ho.FOREARM)
        np.testing.assert_allclose(np.linalg.norm(elbow - shoulder, axis=-1)[reach], ho.UPPER_ARM)
        np.testing.assert_allclose(np.linalg.norm(hand_ - elbow, axis=-1)[reach], ho.FOREARM)


def test_object_dependence(dataset):
    hand = [r for r in dataset if r.labels["action"] == "handover"]
    final_aperture = {o: np.mean([r.receiver.y[-1, 6] for r in hand if r.labels["object"] == o])
                      for o in ("cup", "box", "pen")}
    assert final_aperture["box"] > final_aperture["cup"] > final_aperture["pen"]
    duration = {o: [r.passer.meta["passer_duration_s"] for r in hand if r.labels["object"] == o]
                for o in ("cup", "box", "pen")}
    assert max(duration["pen"]) < min(duration["cup"])


def test_noise_level():
    quiet = ho.make_recording("cup", rng=np.random.default_rng(4), noise_m=0.0)
    noisy = ho.make_recording("cup", rng=np.random.default_rng(4), noise_m=0.003)
    diff = noisy.passer.y - quiet.passer.y
    assert 0.0027 < diff.std() < 0.0033 and abs(diff.mean()) < 5e-4
    assert 0.0013 < (noisy.receiver.y[:, :6] - quiet.receiver.y[:, :6]).std() < 0.0017


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10**6), obj=st.sampled_from(sorted(ho.OBJECTS)),
       action=st.sampled_from(ho.ACTIONS))
def test_progress_is_monotone_from_rest_to_goal(seed, obj, action):
    rec = ho.make_recording(obj, action, rng=np.random.default_rng(seed))
    prog = ho.passer_progress(rec.passer)
    assert prog[0] == 0.0 and prog[-1] == pytest.approx(1.0)
    assert np.all(np.diff(prog) >= 0)
    assert np.all(np.isfinite(rec.passer.y)) and np.all(np.isfinite(rec.receiver.y))


def test_rest_clip_does_not_move():
    rec = ho.make_rest_clip("box", 2.0, rng=np.random.default_rng(0), noise_m=0.0)
    assert rec.passer.duration == pytest.approx(2.0)
    assert np.ptp(rec.passer.y[:, 6:9], axis=0).max() <= 0.0081  # breathing sway only
    assert np.ptp(rec.receiver.y, axis=0).max() < 1e-12
    assert ho.passer_progress(rec.passer).max() == 0.0


def test_bad_input():
    rng = np.random.default_rng(0)
    with pytest.raises(ParameterError, match="unknown object 'vase'"):
        ho.make_recording("vase", rng=rng)
    with pytest.raises(ParameterError, match="unknown action"):
        ho.make_recording("cup", "throw", rng=rng)
    with pytest.raises(ParameterError, match="dt"):
        ho.make_recording("cup", rng=rng, dt=0.5)
    with pytest.raises(ParameterError, match="n_per_object"):
        ho.make_handover_set(0)


# ------------------------------------------------------------------- real paired capture
def _bvh(path, frames):
    """Two subjects (two ROOTs) with position channels only, in metres."""
    def joint(name, kind="ROOT"):
        return (f"{kind} {name}\n{{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition "
                f"Zposition\n End Site\n {{\n  OFFSET 0 0 0\n }}\n}}\n")
    names = ["P_hand", "P_elbow", "R_hand", "R_rsho", "R_lsho"]
    text = "HIERARCHY\n" + "".join(joint(n) for n in names)
    text += f"MOTION\nFrames: {len(frames)}\nFrame Time: 0.01\n"
    text += "\n".join(" ".join(f"{v:.6f}" for v in row) for row in frames) + "\n"
    path.write_text(text)


def test_read_paired_bvh_expresses_passer_in_receiver_frame(tmp_path):
    rng = np.random.default_rng(2)
    n = 12
    rsho, lsho = np.array([1.0, 2.0, 1.4]), np.array([1.0, 2.35, 1.4])  # receiver faces -x
    frames = np.hstack([rng.normal(size=(n, 3)), rng.normal(size=(n, 3)),
                        rng.normal(size=(n, 3)), np.tile(rsho, (n, 1)), np.tile(lsho, (n, 1))])
    f = tmp_path / "pair.bvh"
    _bvh(f, frames)
    rec = ho.read_paired_mocap(f, ["P_hand", "P_elbow"], ["R_hand"],
                               shoulders=("R_rsho", "R_lsho"))
    # frame: origin at the right shoulder, y towards the left one, z up, x = y cross z
    rot = np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, 1]])
    expect = (frames[:, :6].reshape(n, 2, 3) - rsho) @ rot
    np.testing.assert_allclose(rec.passer.y, expect.reshape(n, 6), atol=1e-5)
    np.testing.assert_allclose(rec.receiver.y, frames[:, 6:9] - rsho, atol=1e-5)
    assert rec.passer.dt == pytest.approx(0.01) and rec.passer.meta["synthetic"] is False
    with pytest.raises(DatasetError, match="no marker/joint"):
        ho.read_paired_mocap(f, ["nose"], ["R_hand"], shoulders=("R_rsho", "R_lsho"))


def test_read_paired_c3d_with_aperture(tmp_path):
    ezc3d = pytest.importorskip("ezc3d")
    labels = ["P_hand", "R_hand", "R_rsho", "R_lsho", "R_thumb", "R_index"]
    n = 15
    rng = np.random.default_rng(5)
    pts = np.ones((4, len(labels), n))
    pts[:3] = rng.normal(size=(3, len(labels), n))
    pts[:3, 2] = np.array([0.0, 0.0, 0.0])[:, None]     # right shoulder at the origin
    pts[:3, 3] = np.array([0.0, 1.0, 0.0])[:, None]     # left shoulder along +y
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [100]
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(labels)
    c["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    c["data"]["points"] = pts
    f = tmp_path / "pair.c3d"
    c.write(str(f))
    rec = ho.read_paired_mocap(f, ["P_hand"], ["R_hand"], shoulders=("R_rsho", "R_lsho"),
                               aperture=("R_thumb", "R_index"), scale=0.001)
    np.testing.assert_allclose(rec.passer.y, pts[:3, 0].T * 0.001, atol=1e-9)
    np.testing.assert_allclose(rec.receiver.y[:, 3],
                               np.linalg.norm(pts[:3, 4] - pts[:3, 5], axis=0) * 0.001, atol=1e-9)
    assert rec.receiver.meta["hand_config_columns"] == [3]


def test_read_paired_rejects_other_formats(tmp_path):
    f = tmp_path / "pair.txt"
    f.write_text("x")
    with pytest.raises(DatasetError, match=".c3d or .bvh"):
        ho.read_paired_mocap(f, ["a"], ["b"], shoulders=("c", "d"))
