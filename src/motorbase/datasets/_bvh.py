"""A small parser for BVH (Biovision hierarchy) motion capture files, and their kinematics.

Format: ``HIERARCHY`` with nested ``ROOT`` / ``JOINT`` / ``End Site`` blocks, each with an
``OFFSET x y z`` and (not for end sites) ``CHANNELS n name ...``; then ``MOTION``,
``Frames: T``, ``Frame Time: dt`` and ``T`` rows of channel values in hierarchy order.
Used by :func:`motorbase.datasets.importers.read_bvh`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["BvhJoint", "forward_kinematics", "parse_bvh"]

_CHANNELS = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"}


@dataclass(frozen=True)
class BvhJoint:
    """One joint (or end site: no channels) with its parent index (-1 for a root)."""

    name: str
    parent: int
    offset: tuple[float, float, float]
    channels: tuple[str, ...]
    first_channel: int


class _Tokens:
    def __init__(self, text: str) -> None:
        self.items = text.split()
        self.pos = 0

    def next(self, what: str) -> str:
        if self.pos >= len(self.items):
            raise ValueError(f"file ends while reading {what}")
        self.pos += 1
        return self.items[self.pos - 1]

    def expect(self, word: str) -> None:
        got = self.next(repr(word))
        if got != word:
            raise ValueError(f"expected {word!r}, found {got!r} (token {self.pos})")

    def number(self, what: str) -> float:
        token = self.next(what)
        try:
            return float(token)
        except ValueError:
            raise ValueError(f"{what}: {token!r} is not a number (token {self.pos})") from None


def _joint(tok: _Tokens, name: str, parent: int, joints: list[BvhJoint], n_ch: int) -> int:
    """Parse the ``{ ... }`` block of a joint; return the running channel count."""
    tok.expect("{")
    tok.expect("OFFSET")
    offset = tuple(tok.number(f"OFFSET of {name}") for _ in range(3))
    channels: tuple[str, ...] = ()
    if name.endswith("/End Site"):
        tok.expect("}")
        joints.append(BvhJoint(name, parent, offset, (), n_ch))  # type: ignore[arg-type]
        return n_ch
    tok.expect("CHANNELS")
    count = int(tok.number(f"CHANNELS of {name}"))
    channels = tuple(tok.next(f"channel of {name}") for _ in range(count))
    unknown = [c for c in channels if c not in _CHANNELS]
    if unknown:
        raise ValueError(f"joint {name!r} has unknown channels {unknown}")
    index = len(joints)
    joints.append(BvhJoint(name, parent, offset, channels, n_ch))  # type: ignore[arg-type]
    n_ch += count
    while True:
        word = tok.next(f"body of joint {name}")
        if word == "}":
            return n_ch
        if word == "JOINT":
            n_ch = _joint(tok, tok.next("joint name"), index, joints, n_ch)
        elif word == "End":
            tok.expect("Site")
            n_ch = _joint(tok, f"{name}/End Site", index, joints, n_ch)
        else:
            raise ValueError(f"unexpected {word!r} in joint {name!r} (token {tok.pos})")


def parse_bvh(text: str) -> tuple[list[BvhJoint], float, np.ndarray]:
    """Parse BVH text into ``(joints, frame_time_s, motion (T, C))``; ``ValueError`` if bad."""
    tok = _Tokens(text)
    tok.expect("HIERARCHY")
    joints: list[BvhJoint] = []
    n_ch = 0
    while (word := tok.next("ROOT or MOTION")) != "MOTION":
        if word != "ROOT":
            raise ValueError(f"expected ROOT or MOTION, found {word!r}")
        n_ch = _joint(tok, tok.next("root name"), -1, joints, n_ch)
    if not joints:
        raise ValueError("the hierarchy has no ROOT joint")
    tok.expect("Frames:")
    n_frames = int(tok.number("Frames"))
    tok.expect("Frame")
    tok.expect("Time:")
    dt = tok.number("Frame Time")
    values = tok.items[tok.pos:]
    if n_frames < 2 or not dt > 0:
        raise ValueError(f"need Frames >= 2 and Frame Time > 0, got {n_frames} and {dt}")
    if len(values) != n_frames * n_ch:
        raise ValueError(f"MOTION holds {len(values)} values; {n_frames} frames x {n_ch} "
                         f"channels need {n_frames * n_ch}")
    try:
        motion = np.array(values, dtype=float).reshape(n_frames, n_ch)
    except ValueError as exc:
        raise ValueError(f"non-numeric MOTION value: {exc}") from None
    return joints, dt, motion


def forward_kinematics(joints: list[BvhJoint], motion: np.ndarray) -> np.ndarray:
    """World positions of every joint, shape (T, 3 J), in the file's length unit.

    Local rotation ``R = R_c1 R_c2 R_c3`` over the joint's rotation channels in listed order
    (intrinsic Euler angles in degrees, scipy ``Rotation.from_euler`` with upper-case axes);
    local translation ``OFFSET + (Xposition, Yposition, Zposition)``; world
    ``R_w = R_w,parent R``, ``p_w = p_w,parent + R_w,parent t``.
    """
    from scipy.spatial.transform import Rotation

    n = motion.shape[0]
    rotations: list[Rotation] = []
    positions = np.zeros((n, 3 * len(joints)))
    for j, joint in enumerate(joints):
        trans = np.tile(np.asarray(joint.offset, dtype=float), (n, 1))
        axes, cols = "", []
        for k, ch in enumerate(joint.channels):
            col = motion[:, joint.first_channel + k]
            if ch.endswith("position"):
                trans[:, "XYZ".index(ch[0])] += col
            else:
                axes += ch[0]
                cols.append(col)
        local = Rotation.from_euler(axes, np.stack(cols, axis=1), degrees=True) if axes \
            else Rotation.identity(n)
        if joint.parent < 0:
            rotations.append(local)
            positions[:, 3 * j:3 * j + 3] = trans
        else:
            parent_rot = rotations[joint.parent]
            p = joint.parent
            positions[:, 3 * j:3 * j + 3] = positions[:, 3 * p:3 * p + 3] + parent_rot.apply(trans)
            rotations.append(parent_rot * local)
    return positions
