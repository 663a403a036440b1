"""Conversions between Pinocchio's and MuJoCo's vectors of one robot (:class:`MujocoConversions`,
mixed into :class:`natmo.robot.Robot`).

Pinocchio's configuration vector is canonical inside natmo. This module is the *only* place that
converts to and from MuJoCo's ``qpos``/``qvel``/``qacc``/``qfrc``. For the free-flyer (measured
to ~1e-13 on these machines with the same MJCF):

* quaternion: Pinocchio stores ``xyzw``, MuJoCo ``wxyz``;
* velocity: ``v_pin[:3] = R^T v_mj[:3]`` (MuJoCo's free-joint linear velocity is in the world
  frame, its angular velocity in the local frame, as Pinocchio's);
* acceleration: ``a_pin[:3] = R^T a_mj[:3] - omega x v_pin[:3]``;
* generalized force: ``qfrc_mj[:3] = R tau_pin[:3]``.

Joints are matched by name, so the two engines may order them differently.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from natmo.errors import ConfigurationError, ModelError

__all__ = ["MujocoConversions", "numeric_vector"]


class MujocoConversions:
    """The Pinocchio <-> MuJoCo conversions of a robot's state, forces and accelerations.

    A mixin: the class that uses it (:class:`~natmo.robot.Robot`) provides ``mj_model`` (the robot
    alone in MuJoCo), ``joint_names``, ``nq``, ``nv``, ``config``, ``check_q`` and ``check_v``, and
    calls :meth:`index_mujoco_joints` once those exist.
    """

    def index_mujoco_joints(self) -> None:
        """Match the joints of :attr:`mj_model` to Pinocchio's by name (the constructor calls this once).

        Raises:
            ModelError: MuJoCo's model has no free joint at the root, lacks a joint, or has other sizes.
        """
        m = self.mj_model
        if m.njnt < 1 or m.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE:
            raise ModelError(f"{self.config.model_path}: MuJoCo sees no free joint at the root")
        qadr, vadr = [], []
        for name in self.joint_names:
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            if jid < 0:
                raise ModelError(f"{self.config.model_path}: joint {name!r} is in Pinocchio's model but not MuJoCo's")
            qadr.append(m.jnt_qposadr[jid])
            vadr.append(m.jnt_dofadr[jid])
        if m.nq != self.nq or m.nv != self.nv:
            raise ModelError(
                f"{self.config.model_path}: MuJoCo has nq={m.nq}, nv={m.nv}; Pinocchio {self.nq}, {self.nv}"
            )
        self._mj_qadr = np.array(qadr, dtype=int)
        self._mj_vadr = np.array(vadr, dtype=int)
        self._mj_free_q = int(m.jnt_qposadr[0])
        self._mj_free_v = int(m.jnt_dofadr[0])

    @property
    def mj_dof_indices(self) -> np.ndarray:
        """MuJoCo dof address of each actuated joint, joints in Pinocchio order (read-only)."""
        view = self._mj_vadr.view()
        view.flags.writeable = False
        return view

    def geom_height(self, q: np.ndarray) -> float:
        """Top of the highest collision geom above the lowest [m] at ``q`` (MuJoCo's geom AABBs)."""
        d = mujoco.MjData(self.mj_model)
        self.to_mujoco(q, d)
        mujoco.mj_kinematics(self.mj_model, d)
        top = bottom = None
        for g in range(self.mj_model.ngeom):
            r = self.mj_model.geom_rbound[g]
            aabb = self.mj_model.geom_aabb[g]
            center = d.geom_xpos[g] + d.geom_xmat[g].reshape(3, 3) @ aabb[:3]
            half = np.abs(d.geom_xmat[g].reshape(3, 3)) @ aabb[3:]
            hz = min(half[2], r)
            top = center[2] + hz if top is None else max(top, center[2] + hz)
            bottom = center[2] - hz if bottom is None else min(bottom, center[2] - hz)
        return float(top - bottom)

    def q_to_mujoco(self, q) -> np.ndarray:
        """Pinocchio q -> MuJoCo qpos."""
        q = self.check_q(q)
        qpos = np.zeros(self.nq)
        f = self._mj_free_q
        qpos[f : f + 3] = q[:3]
        qpos[f + 3] = q[6]
        qpos[f + 4 : f + 7] = q[3:6]
        qpos[self._mj_qadr] = q[7:]
        return qpos

    def q_from_mujoco(self, qpos) -> np.ndarray:
        """MuJoCo qpos -> Pinocchio q."""
        qpos = numeric_vector(qpos, self.nq, "qpos")
        f = self._mj_free_q
        q = np.empty(self.nq)
        q[:3] = qpos[f : f + 3]
        q[3:6] = qpos[f + 4 : f + 7]
        q[6] = qpos[f + 3]
        q[7:] = qpos[self._mj_qadr]
        return self.check_q(q)

    def _rotation(self, q: np.ndarray) -> np.ndarray:
        return pin.Quaternion(q[6], q[3], q[4], q[5]).normalized().toRotationMatrix()

    def v_to_mujoco(self, q, v) -> np.ndarray:
        """Pinocchio v (at q) -> MuJoCo qvel."""
        q, v = self.check_q(q), self.check_v(v)
        out = np.zeros(self.nv)
        f = self._mj_free_v
        out[f : f + 3] = self._rotation(q) @ v[:3]
        out[f + 3 : f + 6] = v[3:6]
        out[self._mj_vadr] = v[6:]
        return out

    def v_from_mujoco(self, q, qvel) -> np.ndarray:
        """MuJoCo qvel -> Pinocchio v (q is Pinocchio's configuration)."""
        q, qvel = self.check_q(q), numeric_vector(qvel, self.nv, "qvel")
        f = self._mj_free_v
        v = np.empty(self.nv)
        v[:3] = self._rotation(q).T @ qvel[f : f + 3]
        v[3:6] = qvel[f + 3 : f + 6]
        v[6:] = qvel[self._mj_vadr]
        return v

    def a_to_mujoco(self, q, v, a) -> np.ndarray:
        """Pinocchio a (at q, v) -> MuJoCo qacc."""
        q, v, a = self.check_q(q), self.check_v(v), self.check_v(a, "a")
        a_lin = a[:3] + np.cross(v[3:6], v[:3])
        out = self.v_to_mujoco(q, np.concatenate([a_lin, a[3:]]))
        return out

    def a_from_mujoco(self, q, qvel, qacc) -> np.ndarray:
        """MuJoCo qacc -> Pinocchio a."""
        v = self.v_from_mujoco(q, qvel)
        a = self.v_from_mujoco(q, numeric_vector(qacc, self.nv, "qacc"))
        a[:3] -= np.cross(v[3:6], v[:3])
        return a

    def tau_to_mujoco(self, q, tau) -> np.ndarray:
        """Pinocchio generalized force (size nv) -> MuJoCo generalized force (qfrc_*)."""
        return self.v_to_mujoco(q, self.check_v(tau, "tau"))

    def tau_from_mujoco(self, q, qfrc) -> np.ndarray:
        """MuJoCo generalized force -> Pinocchio generalized force."""
        return self.v_from_mujoco(q, numeric_vector(qfrc, self.nv, "qfrc"))

    def to_mujoco(self, q, data: mujoco.MjData, v=None) -> None:
        """Write a Pinocchio state into a MuJoCo data whose model starts with this robot's DOFs."""
        n = self.nq
        data.qpos[:n] = self.q_to_mujoco(q)
        data.qvel[: self.nv] = 0.0 if v is None else self.v_to_mujoco(q, v)

    def from_mujoco(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Read (q, v) in Pinocchio's convention from a MuJoCo data."""
        q = self.q_from_mujoco(data.qpos[: self.nq])
        return q, self.v_from_mujoco(q, data.qvel[: self.nv])


def numeric_vector(x, n: int, name: str) -> np.ndarray:
    """``x`` as a float array of shape ``(n,)``.

    Raises:
        ConfigurationError: Not numeric, the wrong shape or non-finite entries (the message names ``name``).
    """
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(f"{name}: not a numeric vector ({exc})") from None
    if arr.shape != (n,):
        raise ConfigurationError(f"{name}: expected shape ({n},), got {arr.shape}")
    if not np.isfinite(arr).all():
        bad = np.flatnonzero(~np.isfinite(arr)).tolist()
        raise ConfigurationError(f"{name}: non-finite entries at indices {bad}")
    return arr
