"""Two 7-DOF KUKA LWR 4-like arms in MuJoCo: table contact, a held box, wrist F/T sensors.

Extra ``sim`` (``pip install 'motorbase[sim]'``, i.e. ``mujoco>=3.1``); ``mujoco`` is imported
inside the functions and its absence raises :class:`~motorbase.errors.MissingExtraError`.

Model. Each arm is written here from the public kinematic parameters of the KUKA LWR 4
(joint axes z-y-z-y-z-y-z; base-shoulder 0.31 m, upper arm 0.40 m, forearm 0.39 m,
flange 0.078 m; joint limits +-170/120 deg; link masses after Jubien, Gautier, Janot 2014,
IFAC 47(3)), with capsule geometry, a light tool (a wiping pad, 2 cm sphere) on the flange and
a 6-axis force/torque sensor (``force`` + ``torque`` sensors at the wrist site). Scenes:

``"wipe"`` a table whose top lies at ``table_height`` (unknown to the task); the top is a
           light plate on a vertical spring-damper joint of stiffness ``table_stiffness``
           (near-rigid pad-plate contact: MuJoCo's default contact softness lets the pad sink
           about 0.05 mm at 10 N against the spring's 2 mm, so the surface compliance is
           that spring's to ~3 %);
``"box"``  a box held between the two tools, modelled as a stiff 6-D spring (a soft weld
           equality of stiffness ``box_stiffness``) and drawn as a box between the hands;
``"free"`` neither.

Control (1 kHz physics and joint control; references and records every ``dt``, 4 ms by
default, linearly interpolated in between). Cartesian references (tool position, velocity, optionally orientation)
become joint references by differential inverse kinematics on a kinematic copy of the arms
(damped least squares on the 5-D task of tool position and tool-axis direction, the rotation
about the tool axis left free: ``q_d' = J^+ (v + K_ik e) + (I - J^+ J) k_n (q_home - q_d)``), tracked by
joint impedance with gravity and Coriolis compensation:
``tau = K_q (q_d - q) + D_q (q_d' - q') + c(q, q')``.

Friction. Pad and plate slide with Coulomb friction (mu = 0.05) on MuJoCo's elliptic
(exact second-order) friction cone, ``friction_cone="elliptic"``. With the default pyramidal
approximation the sliding pad limit-cycles on the plate: the penetration under 10-13 N stays at
5-50 um and every ~19 ms (52 Hz) it reaches zero, the contact is lost for one 1 ms step (13 N
-> 0.3 N) and the plate springs back (measured on the wiping stroke: 32 losses in 0.7 s, 1 kHz
force ripple 2.6 N rms). A real pad sliding on a table does not do that, and a frictionless
contact (condim 1) shows none either, so it is the cone approximation, not the physics: with the
elliptic cone the contact holds throughout and the ripple is 0.003 N. ``"pyramidal"`` is kept
for comparison.

Measurements (world frame): tool position, velocity and orientation; ``contact_force`` and
``box_force`` = the external force on each tool from the wrist sensor, ``-R s_f - m_tool g``
(the tool's inertia is neglected: it weighs 0.1 kg, so free-air readings are ``-m_tool a``,
about 0.1 N on the wiping stroke), averaged over the 1 kHz readings of each sampling period
(an anti-alias mean, as an F/T sensor's onboard filter would do).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import MissingExtraError, ParameterError

__all__ = ["MujocoArms", "MujocoRecord", "lwr4_arm_xml", "scene_xml", "LWR4", "import_mujoco"]

# KUKA LWR 4 kinematics (m) and approximate link masses (kg)
LWR4 = {"shoulder": 0.31, "upper_arm": 0.40, "forearm": 0.39, "flange": 0.078,
        "limits_deg": (170, 120, 170, 120, 170, 120, 170),
        "masses": (2.7, 2.7, 2.5, 2.5, 1.7, 1.6, 0.3)}
TOOL_MASS = 0.1
TOOL_OFFSET = 0.06     # tool tip beyond the flange (m)
SCENES = ("wipe", "box", "free")
CONES = ("elliptic", "pyramidal")


def import_mujoco() -> Any:
    """Import ``mujoco`` (offscreen rendering through EGL unless MUJOCO_GL is set)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import mujoco
    except ImportError:
        raise MissingExtraError("mujoco", "sim", "the MuJoCo two-arm simulation") from None
    return mujoco


def lwr4_arm_xml(name: str, pos: ArrayLike, yaw_deg: float = 0.0) -> str:
    """MJCF ``<body>`` of one LWR 4-like arm with a tool and wrist F/T site, named ``name``."""
    p = LWR4
    lengths = (0.11, p["shoulder"] - 0.11, 0.20, p["upper_arm"] - 0.20, 0.20,
               p["forearm"] - 0.20, 0.0)
    axes = ("0 0 1", "0 1 0", "0 0 1", "0 -1 0", "0 0 1", "0 1 0", "0 0 1")
    radii = (0.07, 0.065, 0.06, 0.06, 0.055, 0.05, 0.04)
    x, y, z = (float(v) for v in pos)
    head = (f'<body name="{name}_base" pos="{x} {y} {z}" euler="0 0 {np.radians(yaw_deg)}">'
            f'<geom type="cylinder" size="0.08 0.055" pos="0 0 0.055" rgba=".3 .3 .3 1" '
            f'contype="0" conaffinity="0"/>')
    body, close = head, "</body>"
    for i in range(7):
        nxt = lengths[i + 1] if i < 6 else p["flange"]
        lim = LWR4["limits_deg"][i]
        color = ".95 .45 .05 1" if i % 2 else ".85 .85 .85 1"
        body += (f'<body name="{name}_link{i + 1}" pos="0 0 {lengths[i]}">'
                 f'<joint name="{name}_j{i + 1}" axis="{axes[i]}" range="-{lim} {lim}" '
                 f'damping="0.5" armature="0.1"/>'
                 f'<inertial pos="0 0 {nxt / 2}" mass="{LWR4["masses"][i]}" '
                 f'diaginertia="0.02 0.02 0.01"/>'
                 f'<geom type="capsule" fromto="0 0 0 0 0 {max(nxt, 1e-3)}" size="{radii[i]}" '
                 f'rgba="{color}" contype="0" conaffinity="0" mass="0"/>')
        close += "</body>"
    tool = (f'<body name="{name}_tool" pos="0 0 {p["flange"]}">'
            f'<inertial pos="0 0 0.03" mass="{TOOL_MASS}" diaginertia="1e-4 1e-4 1e-4"/>'
            f'<site name="{name}_ft" pos="0 0 0"/>'
            f'<geom name="{name}_pad" type="sphere" size="0.02" pos="0 0 {TOOL_OFFSET - 0.02}" '
            f'rgba=".1 .4 .8 1" contype="1" conaffinity="1" mass="0" friction="0.05 0.005 0.0001"/>'
            f'<site name="{name}_tip" pos="0 0 {TOOL_OFFSET}" size="0.005"/></body>')
    return body + tool + close


def scene_xml(scene: str = "wipe", table_height: float = 0.3, table_stiffness: float = 5000.0,
              box_stiffness: float = 2000.0, base_y: float = 0.45,
              friction_cone: str = "elliptic") -> str:
    """MJCF of the two-arm scene (see the module docstring, also for ``friction_cone``)."""
    if not isinstance(scene, str) or scene not in SCENES:
        raise ParameterError(f"scene must be one of {SCENES}, got {scene!r}")
    if not isinstance(friction_cone, str) or friction_cone not in CONES:
        raise ParameterError(f"friction_cone must be one of {CONES}, got {friction_cone!r}")
    table = ""
    if scene == "wipe":
        # compliant top: a light plate on a vertical spring-damper joint (stiffness k_env); the
        # pad-plate contact is near-rigid, so the surface compliance is ~k_env
        damping = 2.0 * np.sqrt(table_stiffness * 0.5)
        table = (f'<geom name="table" type="box" pos="0.55 0 {table_height - 0.06}" '
                 f'size="0.35 0.5 0.04" rgba=".55 .4 .25 1" contype="0" conaffinity="0"/>'
                 f'<body name="table_top" pos="0.55 0 {table_height - 0.01}">'
                 f'<joint name="table_spring" type="slide" axis="0 0 1" stiffness="{table_stiffness}" '
                 f'damping="{damping}" springref="0"/>'
                 f'<geom name="table_plate" type="box" size="0.35 0.5 0.01" mass="0.5" '
                 f'rgba=".65 .5 .3 1" contype="1" conaffinity="1" friction="0.05 0.005 0.0001"/>'
                 f'</body>')
    sensors = "".join(f'<force name="{a}_force" site="{a}_ft"/><torque name="{a}_torque" '
                      f'site="{a}_ft"/>' for a in ("arm0", "arm1"))
    equality = ""
    if scene == "box":
        damping = 2.0 * np.sqrt(box_stiffness * 1.0)
        equality = (f'<equality><weld name="box" body1="arm0_tool" body2="arm1_tool" '
                    f'solref="-{box_stiffness} -{damping}" solimp="0.99 0.99 0.001"/></equality>')
    return f"""<mujoco model="motorbase_two_lwr4">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"
          cone="{friction_cone}"/>
  <visual><global offwidth="640" offheight="480"/></visual>
  <worldbody>
    <light pos="0.5 0 2.5" dir="0 0 -1" diffuse=".8 .8 .8"/>
    <geom name="floor" type="plane" size="2 2 0.1" rgba=".9 .9 .9 1" contype="0" conaffinity="0"/>
    {lwr4_arm_xml("arm0", (0.0, -base_y, 0.0))}
    {lwr4_arm_xml("arm1", (0.0, base_y, 0.0))}
    {table}
    <body name="box_visual" mocap="true"><geom type="box" size="0.04 0.12 0.04"
      rgba=".2 .7 .3 {0.9 if scene == 'box' else 0}" contype="0" conaffinity="0"/></body>
  </worldbody>
  {equality}
  <sensor>{sensors}</sensor>
</mujoco>"""


def _quat_z_axis(q: np.ndarray) -> np.ndarray:
    """Third column of the rotation matrix of the unit quaternion ``[w, x, y, z]``."""
    w, x, y, z = q
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


class MujocoRecord:
    """Samples of a MuJoCo run, arrays (1, T, A, .) like :class:`~motorbase.sim.PointMassRecord`."""

    def __init__(self, t, position, velocity, orientation, contact_force, box_force, joints,
                 reference, n_valid, stopped, frames) -> None:
        self.t, self.position, self.velocity = t, position, velocity
        self.orientation, self.contact_force, self.box_force = orientation, contact_force, box_force
        self.joints, self.reference = joints, reference
        self.n_valid, self.stopped, self.frames = n_valid, stopped, frames


class MujocoArms:
    """Two LWR 4-like arms following Cartesian references (module docstring).

    Parameters
    ----------
    scene : {"wipe", "box", "free"}
    table_height, table_stiffness, box_stiffness : float
        True table top height (m), contact stiffness (N/m), box spring stiffness (N/m).
    joint_stiffness, joint_damping : float
        Joint impedance K_q (N m/rad) and D_q (N m s/rad).
    ik_gain : float
        K_ik (1/s) of the differential IK.
    orientation : array-like, shape (A, 4) or (T, A, 4), optional
        Tool orientation references (default: pointing down, ``[0, 1, 0, 0]``).
    dt : float
        Sampling step of references and records (s); the physics and the joint controller run
        at 1 kHz in between, the references interpolated linearly.
    friction_cone : {"elliptic", "pyramidal"}
        MuJoCo friction cone of the pad-plate contact (module docstring: the pyramidal one
        makes the sliding pad chatter).
    """

    n_arms = 2
    n_dims = 3
    physics_dt = 1e-3
    #: Whether a learning loop on this scene may be lifted by the Toeplitz method (one impulse
    #: per channel). False for ``"wipe"``: the pad touches and leaves the table (contact
    #: switching), so the impulse response depends on when the impulse comes; 0.1.0 said True.
    #: ``"box"`` / ``"free"``: True as an approximation (the arms' dynamics vary with their
    #: posture); ``ILC.learn`` measures how far the lifted model is off (``model_mismatch``).
    time_invariant = True

    def __init__(self, scene: str = "wipe", table_height: float = 0.3,
                 table_stiffness: float = 5000.0, box_stiffness: float = 2000.0,
                 joint_stiffness: float = 800.0, joint_damping: float = 40.0,
                 ik_gain: float = 20.0, orientation: ArrayLike | None = None,
                 dt: float = 0.004, friction_cone: str = "elliptic") -> None:
        steps = dt / self.physics_dt
        if not np.isfinite(steps) or steps < 1 or abs(steps - round(steps)) > 1e-9:
            raise ParameterError(f"dt must be a whole multiple of the 1 ms physics step, got {dt!r}")
        self.dt, self.substeps = float(dt), int(round(steps))
        mj = import_mujoco()
        self.mj, self.scene = mj, scene
        self.time_invariant = scene != "wipe"
        self.model = mj.MjModel.from_xml_string(scene_xml(scene, table_height, table_stiffness,
                                                          box_stiffness,
                                                          friction_cone=friction_cone))
        self.data, self.kin = mj.MjData(self.model), mj.MjData(self.model)
        self.surfaces = ("table",) if scene == "wipe" else ()
        self.kq, self.dq, self.ik_gain = float(joint_stiffness), float(joint_damping), float(ik_gain)
        m = self.model
        self.tip = [mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, f"arm{a}_tip") for a in range(2)]
        self.ft = [mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, f"arm{a}_ft") for a in range(2)]
        self.dofs = [np.arange(7 * a, 7 * a + 7) for a in range(2)]
        self.sensor_adr = [m.sensor_adr[mj.mj_name2id(m, mj.mjtObj.mjOBJ_SENSOR, f"arm{a}_force")]
                           for a in range(2)]
        self.q_home = np.concatenate([np.radians([25.0, 50.0, 0.0, -80.0, 0.0, 50.0, 0.0]),
                                      np.radians([-25.0, 50.0, 0.0, -80.0, 0.0, 50.0, 0.0])])
        quat = np.tile([0.0, 1.0, 0.0, 0.0], (2, 1)) if orientation is None else orientation
        self.orientation = np.asarray(quat, dtype=float)
        if self.orientation.ndim == 2:
            self.orientation = self.orientation[None]

    # ----------------------------------------------------------- kinematics
    def _tip_pose(self, data: Any, a: int) -> tuple[np.ndarray, np.ndarray]:
        quat = np.empty(4)
        self.mj.mju_mat2Quat(quat, data.site_xmat[self.tip[a]])
        return data.site_xpos[self.tip[a]].copy(), quat

    def _jacobian(self, data: Any, a: int) -> np.ndarray:
        jp, jr = np.zeros((3, self.model.nv)), np.zeros((3, self.model.nv))
        self.mj.mj_jacSite(self.model, data, jp, jr, self.tip[a])
        return np.vstack([jp, jr])[:, self.dofs[a]]

    def _ik_rate(self, q_d: np.ndarray, p_ref, v_ref, quat_ref, full: bool = False) -> np.ndarray:
        """Joint velocity references from the differential IK on the kinematic copy.

        ``full=False``: 5-D task (position + tool-axis direction of ``quat_ref``); ``True``: 6-D
        (the whole orientation ``quat_ref``).
        """
        mj = self.mj
        self.kin.qpos[:14] = q_d
        mj.mj_kinematics(self.model, self.kin)
        mj.mj_comPos(self.model, self.kin)
        qd = np.zeros(14)
        for a in range(2):
            p = self.kin.site_xpos[self.tip[a]]
            rot = self.kin.site_xmat[self.tip[a]].reshape(3, 3)
            jac = self._jacobian(self.kin, a)
            if full:
                quat, err_o = np.empty(4), np.empty(3)
                mj.mju_mat2Quat(quat, self.kin.site_xmat[self.tip[a]])
                target = quat_ref[a] if np.dot(quat_ref[a], quat) >= 0 else -quat_ref[a]
                mj.mju_subQuat(err_o, target, quat)            # body frame
                sel = rot                                      # all three rotations
                err = err_o
            else:
                err = rot[:, :2].T @ np.cross(rot[:, 2], _quat_z_axis(quat_ref[a]))
                sel = rot[:, :2]                               # tilts about tool x, y only
            task = np.vstack([jac[:3], sel.T @ jac[3:]])
            twist = np.concatenate([v_ref[a] + self.ik_gain * (p_ref[a] - p), self.ik_gain * err])
            pinv = task.T @ np.linalg.inv(task @ task.T + 1e-4 * np.eye(task.shape[0]))
            idx = self.dofs[a]
            null = (np.eye(7) - pinv @ task) @ (2.0 * (self.q_home[idx] - q_d[idx]))
            qd[idx] = pinv @ twist + null
        return qd

    def inverse_kinematics(self, positions: ArrayLike, orientations: ArrayLike | None = None,
                           iterations: int = 300) -> np.ndarray:
        """Joint configuration (14,) placing both tool tips at ``positions`` (2, 3)."""
        target = np.asarray(positions, dtype=float)
        quats = self.orientation[0] if orientations is None else np.asarray(orientations, float)
        q = self.q_home.copy()
        for _ in range(iterations):
            q = q + 0.05 * self._ik_rate(q, target, np.zeros((2, 3)), quats)
        return q

    # ------------------------------------------------------------ simulate
    def _external_forces(self) -> np.ndarray:
        """External force on each tool (world, N) from the wrist sensors, shape (2, 3)."""
        out = np.empty((2, 3))
        for a in range(2):
            s_f = self.data.sensordata[self.sensor_adr[a]:self.sensor_adr[a] + 3]
            rot = self.data.site_xmat[self.ft[a]].reshape(3, 3)
            out[a] = -rot @ s_f - TOOL_MASS * self.model.opt.gravity
        return out

    def simulate(self, ref_p: ArrayLike, ref_v: ArrayLike | None = None,
                 correction: Any = None, render_every: int = 0,
                 renderer: Any = None) -> MujocoRecord:
        """Follow tool references ``ref_p`` (T, 2, 3) or (1, T, 2, 3) sampled every ``dt``.

        ``correction`` is the in-trial hook of :meth:`motorbase.sim.PointMassArms.simulate`
        (``contact_force`` and ``box_force`` are both the sensed external force). With
        ``render_every > 0`` and a ``mujoco.Renderer``, frames are kept every that many steps.
        """
        ref_p = np.asarray(ref_p, dtype=float)
        ref_p = ref_p[None] if ref_p.ndim == 3 else ref_p
        if ref_p.ndim != 4 or ref_p.shape[0] != 1 or ref_p.shape[2:] != (2, 3):
            raise ParameterError(f"MujocoArms follows one reference of shape (T, 2, 3), "
                                 f"got {ref_p.shape}")
        ref_v = np.gradient(ref_p, self.dt, axis=1) if ref_v is None else np.array(
            ref_v, dtype=float).reshape(ref_p.shape)
        ref_p, ref_v = ref_p[0].copy(), ref_v[0].copy()
        n_t = ref_p.shape[0]
        quat_ref = (self.orientation if self.orientation.shape[0] == n_t
                    else np.broadcast_to(self.orientation[:1], (n_t, 2, 4)))
        mj, m, d = self.mj, self.model, self.data
        mj.mj_resetData(m, d)
        q_d = self.inverse_kinematics(ref_p[0], quat_ref[0])
        d.qpos[:14] = q_d
        mj.mj_forward(m, d)
        self._set_box_rest()
        d.qfrc_applied[:14] = d.qfrc_bias[:14]          # hold still: consistent first sensor reading
        mj.mj_forward(m, d)
        full = self.scene == "box"     # the weld holds the relative orientation: keep the yaw
        if full:
            self.kin.qpos[:14] = q_d
            mj.mj_kinematics(m, self.kin)
            start = np.array([self._tip_pose(self.kin, a)[1] for a in range(2)])
            quat_ref = np.broadcast_to(start, (n_t, 2, 4))
        shape = (1, n_t, 2)
        pos, vel = np.full(shape + (3,), np.nan), np.full(shape + (3,), np.nan)
        quat, force = np.full(shape + (4,), np.nan), np.full(shape + (3,), np.nan)
        joints = np.full((1, n_t, 14), np.nan)
        frames, n_valid, stopped = [], n_t, False
        sensed = np.zeros((2, 3))
        for k in range(n_t):
            for a in range(2):
                p, qa = self._tip_pose(d, a)
                pos[0, k, a], quat[0, k, a] = p, qa
                jac = self._jacobian(d, a)
                vel[0, k, a] = jac[:3] @ d.qvel[self.dofs[a]]
            force[0, k] = self._external_forces() if k == 0 else sensed / self.substeps
            joints[0, k] = d.qpos[:14]
            if self.scene == "box":
                d.mocap_pos[0] = 0.5 * (pos[0, k, 0] + pos[0, k, 1])
            if renderer is not None and render_every and k % render_every == 0:
                renderer.update_scene(d, camera=self._camera())
                frames.append(renderer.render().copy())
            if k == n_t - 1:
                break
            if correction is not None:
                out = correction(k, pos[:, k], vel[:, k], force[:, k], force[:, k])
                if out is None:
                    n_valid, stopped = k + 1, True
                    break
                ref_p[k + 1] += out[0][0]
                ref_v[k + 1] += out[1][0]
            sensed = np.zeros((2, 3))
            for j in range(1, self.substeps + 1):
                w = j / self.substeps
                p_j = (1 - w) * ref_p[k] + w * ref_p[k + 1]
                v_j = (1 - w) * ref_v[k] + w * ref_v[k + 1]
                qd_d = self._ik_rate(q_d, p_j, v_j, quat_ref[k + 1], full)
                q_d = q_d + qd_d * self.physics_dt
                d.qfrc_applied[:14] = (self.kq * (q_d - d.qpos[:14])
                                       + self.dq * (qd_d - d.qvel[:14]) + d.qfrc_bias[:14])
                mj.mj_step(m, d)
                mj.mj_rnePostConstraint(m, d)
                mj.mj_sensorAcc(m, d)
                sensed += self._external_forces()
        return MujocoRecord(self.dt * np.arange(n_t), pos, vel, quat, force, force, joints,
                            ref_p[None], n_valid, stopped, frames)

    def _set_box_rest(self) -> None:
        """Rest pose of the box weld = the tools' relative pose now; place the box drawing."""
        mj, m, d = self.mj, self.model, self.data
        p0, p1 = d.xpos[m.body("arm0_tool").id], d.xpos[m.body("arm1_tool").id]
        if self.scene == "box":
            r0 = d.xmat[m.body("arm0_tool").id].reshape(3, 3)
            r1 = d.xmat[m.body("arm1_tool").id].reshape(3, 3)
            rel = np.empty(4)
            mj.mju_mat2Quat(rel, (r0.T @ r1).ravel())
            m.eq_data[0, 3:6] = r0.T @ (p1 - p0)
            m.eq_data[0, 6:10] = rel
        mid = 0.5 * (d.site_xpos[self.tip[0]] + d.site_xpos[self.tip[1]])
        d.mocap_pos[0] = mid

    def _camera(self) -> Any:
        cam = self.mj.MjvCamera()
        cam.lookat[:] = (0.45, 0.0, 0.35)
        cam.distance, cam.azimuth, cam.elevation = 2.0, 150.0, -25.0
        return cam

    def renderer(self, height: int = 360, width: int = 480) -> Any:
        """An offscreen ``mujoco.Renderer`` (EGL); raises RuntimeError if no GL context."""
        return self.mj.Renderer(self.model, height, width)
