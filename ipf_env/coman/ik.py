"""Analytic inverse kinematics of COMAN's legs and waist.

Leg chain from the pelvis (URDF order): HipSag (y), HipLat (x), HipYaw (z), KneeSag (y),
AnkLat (x), AnkSag (y). The hip pitch axis comes first; the 0.0496 m lateral offset to the
roll axis lies along that pitch axis, so the roll-axis centre ``h`` is fixed in the pelvis
frame, and the three hip axes meet on the thigh axis. The hip yaw is needed even for a
level foot: with the hip pitched, a roll about the (pitched) hip roll axis also yaws the
foot (a 5-DoF solution without the yaw twisted the pelvis 6-10 deg on the ground).

Waist: the torso's roll/pitch relative to the pelvis through WaistLat (axis tilted 20 deg
in the x-z plane), WaistSag and WaistYaw; the yaw cancels the tilted axis' yaw component
(small-angle map, second-order accurate).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def leg_ik(p_ankle_pelvis: np.ndarray, R_foot_pelvis: np.ndarray | None, hip: np.ndarray, L1: float,
           L2: float) -> tuple[np.ndarray, bool]:
    """Joint angles [HipSag, HipLat, HipYaw, KneeSag, AnkLat, AnkSag] for an ankle pose (6 DoF).

    Solved from the foot side: the hip centre seen from the ankle in the foot frame,
    ``r = R_F^T (h - a) = R_y(-q6) R_x(-q5) (R_y(-q4) [0, 0, L1] + [0, 0, L2])``, gives the
    knee (|r|), ankle roll and ankle pitch; the hip is then the rotation
    ``R_y(q1) R_x(q2) R_z(q3) = R_F (R_y(q4) R_x(q5) R_y(q6))^T`` (pelvis frame),
    decomposed in the pitch-roll-yaw order of COMAN's hip.

    Args:
        p_ankle_pelvis: ankle position in the pelvis frame, m.
        R_foot_pelvis: foot orientation in the pelvis frame (None: the identity, a level foot
            under a level pelvis; the fast path used while walking).
        hip: hip roll-axis centre in the pelvis frame, m.
        L1, L2: thigh and shank lengths, m.

    Returns the angles and whether the target was reachable (if not, the leg is stretched
    towards it).
    """
    r = hip - p_ankle_pelvis if R_foot_pelvis is None else R_foot_pelvis.T @ (hip - p_ankle_pelvis)
    q4, q5, q6, reachable = _knee_and_ankle(np.ascontiguousarray(r, dtype=float), L1, L2)
    if R_foot_pelvis is None:
        q1, q2, q3 = _level_hip(q4, q5, q6)
        return np.array([q1, q2, q3, q4, q5, q6]), reachable
    N = R_foot_pelvis @ (rot_y(q4) @ rot_x(q5) @ rot_y(q6)).T
    q2 = math.asin(min(max(-N[1, 2], -1.0), 1.0))
    q1 = math.atan2(N[0, 2], N[2, 2])
    q3 = math.atan2(N[1, 0], N[1, 1])
    return np.array([q1, q2, q3, q4, q5, q6]), reachable


@njit(cache=True, error_model="numpy")
def _knee_and_ankle(r: np.ndarray, L1: float, L2: float) -> tuple[float, float, float, bool]:
    """Knee, ankle roll and ankle pitch from the hip centre seen from the ankle in the foot frame
    (:func:`leg_ik`), and whether ``|r|`` is within the leg's reach."""
    d2 = np.dot(r, r)
    cos_k = (d2 - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
    reachable = -1.0 <= cos_k <= 1.0
    cos_k = min(max(cos_k, -1.0), 1.0)
    q4 = math.acos(cos_k)
    wx = -L1 * math.sin(q4)
    wz = L1 * math.cos(q4) + L2
    q5 = math.asin(min(max(r[1] / wz, -1.0), 1.0))
    c5 = math.cos(q5)
    q6 = (math.atan2(wx, c5 * wz) - math.atan2(r[0], r[2]) + math.pi) % (2.0 * math.pi) - math.pi  # in [-pi, pi)
    return q4, q5, q6, reachable


@njit(cache=True, error_model="numpy")
def _level_hip(q4: float, q5: float, q6: float) -> tuple[float, float, float]:
    """The hip angles of a level foot under a level pelvis: ``N = R_y(-q6) R_x(-q5) R_y(-q4)``,
    its entries written out, decomposed as in :func:`leg_ik`."""
    c4, s4, c5, s5, c6, s6 = math.cos(q4), math.sin(q4), math.cos(q5), math.sin(q5), math.cos(q6), math.sin(q6)
    q1 = math.atan2(-c6 * s4 - s6 * c5 * c4, c6 * c5 * c4 - s6 * s4)
    q2 = math.asin(min(max(-s5 * c4, -1.0), 1.0))
    q3 = math.atan2(s5 * s4, c5)
    return q1, q2, q3


@njit(cache=True, error_model="numpy")
def level_leg_ik(p_ankle_pelvis: np.ndarray, hip: np.ndarray, L1: float, L2: float) -> tuple[np.ndarray, bool]:
    """:func:`leg_ik` for a level foot under a level pelvis (``R_foot_pelvis`` None), compiled
    (the whole-body IK runs it every IK period for both legs)."""
    q4, q5, q6, reachable = _knee_and_ankle(hip - p_ankle_pelvis, L1, L2)
    q1, q2, q3 = _level_hip(q4, q5, q6)
    return np.array([q1, q2, q3, q4, q5, q6]), reachable


@njit(cache=True, error_model="numpy")
def waist_angles(roll: float, pitch: float, lat_axis: np.ndarray) -> np.ndarray:
    """[WaistLat, WaistSag, WaistYaw] giving the torso a roll and pitch relative to the pelvis."""
    q_lat = roll / lat_axis[0]
    return np.array([q_lat, pitch, -lat_axis[2] * q_lat])


@njit(cache=True, error_model="numpy")
def level_body_ik(q, com_target, com_offset, roll, pitch, lat_axis, qpos_waist, ankle_l, ankle_r, hip_l, hip_r,
                  qpos_leg_l, qpos_leg_r, L1, L2) -> bool:
    """The whole-body IK of a level pelvis and level feet into ``q`` (full qpos), compiled:
    the pelvis at ``com_target - com_offset``, the waist from :func:`waist_angles`, each leg from
    :func:`level_leg_ik`. Returns whether both ankles were reachable."""
    for k in range(3):
        q[k] = com_target[k] - com_offset[k]
    q[3], q[4], q[5], q[6] = 1.0, 0.0, 0.0, 0.0
    waist = waist_angles(roll, pitch, lat_axis)
    for k in range(3):
        q[qpos_waist[k]] = waist[k]
    pelvis = q[0:3].copy()
    sol, ok_l = level_leg_ik(ankle_l - pelvis, hip_l, L1, L2)
    for k in range(6):
        q[qpos_leg_l[k]] = sol[k]
    sol, ok_r = level_leg_ik(ankle_r - pelvis, hip_r, L1, L2)
    for k in range(6):
        q[qpos_leg_r[k]] = sol[k]
    return ok_l and ok_r


def roll_pitch(R: np.ndarray) -> tuple[float, float]:
    """Roll and pitch (ZYX Euler) of a rotation matrix."""
    return math.atan2(R[2, 1], R[2, 2]), math.asin(max(-1.0, min(1.0, -R[2, 0])))
