"""Oracles of the four task-space laws: the maths as the papers write it, for reading.

Written apart from the package's algebra (``dq_taskspace.geometry.dualquat``) and from the
compiled core: poses as rotation matrices and base-frame translations (Pinocchio's SE3), twists
as body twists in paper order ``[ω, v]``. Each function maps the EE pose ``x`` (8, a unit dual
quaternion ``q + ε ½ t ∘ q``), its body twist, the reference ``(x_d, ω̂_d, Ω̂_d)`` and the gains
to the desired body-twist derivative ``ω̂̇*`` (6,) [rad/s², m/s²], EE frame.

The dq law is its first call after construction (λ = sign of the error's scalar part, so
``λ ê`` is on the short sheet); the hysteresis of later calls is tested in tests/unit.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def quat_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of ``[w, x, y, z]`` quaternions (paper eq. 1)."""
    aw, av, bw, bv = a[0], a[1:], b[0], b[1:]
    return np.r_[aw * bw - av @ bv, aw * bv + bw * av + np.cross(av, bv)]


def pose(x: np.ndarray) -> pin.SE3:
    """The SE3 of a unit dual quaternion: R of ``q``, ``t = 2 q° ∘ q*`` (base frame)."""
    q = np.asarray(x[:4], dtype=float)
    t = 2.0 * quat_product(x[4:], q * [1.0, -1.0, -1.0, -1.0])[1:]
    return pin.SE3(pin.Quaternion(q[0], q[1], q[2], q[3]).matrix(), t)


def motion(twist: np.ndarray) -> pin.Motion:
    """A paper-order twist ``[ω, v]`` as a Pinocchio Motion (linear first)."""
    return pin.Motion(np.asarray(twist[3:], dtype=float), np.asarray(twist[:3], dtype=float))


def paper(m: pin.Motion) -> np.ndarray:
    """A Pinocchio Motion as a paper-order twist ``[ω, v]``."""
    return np.r_[m.angular, m.linear]


def error_kinematics(x, twist, x_d, twist_d, dtwist_d):
    """Eq. 36–39: ``T_e = T_d⁻¹ T``, ``W = Ad_{T_e⁻¹} ω̂_d`` (the reference twist in the EE
    frame), ``ω̂_e = ω̂ − W`` and ``U_tr = Ad_{T_e⁻¹} Ω̂_d + W × ω̂_e`` (motion cross product)."""
    T, Td = pose(x), pose(x_d)
    Te = Td.inverse() * T
    W = Te.actInv(motion(twist_d))
    we = motion(twist) - W
    u = Te.actInv(motion(dtwist_d)) + W.cross(we)
    return T, Td, Te, paper(we), paper(u)


def dq_law(x, twist, x_d, twist_d, dtwist_d, kp, kd) -> np.ndarray:
    """Eq. 41: ``U_tr − 2 K_p ∘ log(λ ê) − K_d ∘ ω̂_e``, with ``2 log(λê) = [θ, p_e]``: θ the
    rotation vector of the error on its short sheet, ``p_e = Rᵀ(t − t_d)``."""
    T, Td, Te, we, u = error_kinematics(x, twist, x_d, twist_d, dtwist_d)
    p_e = T.rotation.T @ (T.translation - Td.translation)
    return u - kp * np.r_[pin.log3(Te.rotation), p_e] - kd * we


def se3_law(x, twist, x_d, twist_d, dtwist_d, kp, kd) -> np.ndarray:
    """Bullo & Murray: ``U_tr − K_p ∘ log6(T_d⁻¹ T) − K_d ∘ ω̂_e``."""
    _, _, Te, we, u = error_kinematics(x, twist, x_d, twist_d, dtwist_d)
    return u - kp * paper(pin.log6(Te)) - kd * we


def geodesic_law(x, twist, x_d, twist_d, dtwist_d, kp, kd) -> np.ndarray:
    """Rotation on SO(3) as the se3 law; translation a PD in the base frame:
    ``ẗ* = ẗ_d − K_p(t − t_d) − K_d(ṫ − ṫ_d)``, ``v̇* = Rᵀ ẗ* − ω × v`` (``ṫ = R v``,
    ``ṫ_d = R_d v_d``, ``ẗ_d = R_d (Ω_d,v + ω_d × v_d)``)."""
    T, Td, Te, we, u = error_kinematics(x, twist, x_d, twist_d, dtwist_d)
    R, Rd = T.rotation, Td.rotation
    w, v = twist[:3], twist[3:]
    td_dot = Rd @ twist_d[3:]
    td_ddot = Rd @ (dtwist_d[3:] + np.cross(twist_d[:3], twist_d[3:]))
    t_ddot = td_ddot - kp[3:] * (T.translation - Td.translation) - kd[3:] * (R @ v - td_dot)
    rot = u[:3] - kp[:3] * pin.log3(Te.rotation) - kd[:3] * we[:3]
    return np.r_[rot, R.T @ t_ddot - np.cross(w, v)]


def decoupled_law(x, twist, x_d, twist_d, dtwist_d, kp, kd) -> np.ndarray:
    """The paper's Fig. 3 "conventional" law: PD on ``(log3 R_e, p_e)`` with the velocity
    ``ṗ_e = v_e − ω_e × p_e``, so ``p̈_e = −K_p p_e − K_d ṗ_e`` exactly."""
    T, Td, Te, we, u = error_kinematics(x, twist, x_d, twist_d, dtwist_d)
    p_e = T.rotation.T @ (T.translation - Td.translation)
    w_e, v_e = we[:3], we[3:]
    p_dot = v_e - np.cross(w_e, p_e)
    w_dot = -kp[:3] * pin.log3(Te.rotation) - kd[:3] * w_e
    p_ddot = -kp[3:] * p_e - kd[3:] * p_dot
    return u + np.r_[w_dot, p_ddot + np.cross(w_dot, p_e) + np.cross(w_e, p_dot)]


ORACLES = {"dq": dq_law, "se3": se3_law, "geodesic": geodesic_law, "decoupled": decoupled_law}
