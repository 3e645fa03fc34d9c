"""UR10 (CB-series) kinematics from its published DH parameters: forward kinematics and the closed-form
inverse (the 8 solutions of a UR arm), in the base frame, metres and radians.

Poses are 4x4 homogeneous matrices here; `X_base_flange` is the flange (tool0) in the base frame."""

from __future__ import annotations

import math

import numpy as np

D = np.array([0.1273, 0.0, 0.0, 0.163941, 0.1157, 0.0922])
A = np.array([0.0, -0.612, -0.5723, 0.0, 0.0, 0.0])
ALPHA = np.array([np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])
JOINT_LIMIT_RAD = 2 * np.pi  # every UR10 joint turns ±360°
MAX_JOINT_SPEED = np.array([2.09, 2.09, 3.14, 3.14, 3.14, 3.14])  # rad/s: 120°/s base and shoulder, 180°/s rest


_CA, _SA = np.cos(ALPHA).round(15), np.sin(ALPHA).round(15)


def dh(i: int, theta: float) -> np.ndarray:
    """Standard DH link transform of joint i at angle theta: Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = _CA[i], _SA[i]
    return np.array([[ct, -st * ca, st * sa, A[i] * ct],
                     [st, ct * ca, -ct * sa, A[i] * st],
                     [0.0, sa, ca, D[i]],
                     [0.0, 0.0, 0.0, 1.0]])


def fk(q) -> np.ndarray:
    """X_base_flange for joint angles q."""
    X = np.eye(4)
    for i in range(6):
        X = X @ dh(i, q[i])
    return X


def fk_frames(q) -> list[np.ndarray]:
    """X_base_link_i for i = 1..6 (the frames after each joint)."""
    frames, X = [], np.eye(4)
    for i in range(6):
        X = X @ dh(i, q[i])
        frames.append(X.copy())
    return frames


def rigid_inverse(X: np.ndarray) -> np.ndarray:
    inv = np.eye(4)
    inv[:3, :3] = X[:3, :3].T
    inv[:3, 3] = -X[:3, :3].T @ X[:3, 3]
    return inv


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


def ik(X_base_flange: np.ndarray, tol: float = 1e-9) -> list[np.ndarray]:
    """Every joint solution (angles in (-pi, pi]) reaching X_base_flange; empty when it is out of reach.

    The classic UR derivation: shoulder from the wrist centre, wrist 2 from the flange position, wrist 3
    from the orientation, then a planar two-link elbow."""
    T = X_base_flange
    p05 = T @ np.array([0.0, 0.0, -D[5], 1.0])
    r = np.hypot(p05[0], p05[1])
    if r < abs(D[3]) - tol:
        return []  # the wrist centre is inside the cylinder the shoulder offset sweeps
    solutions = []
    phi = np.arctan2(p05[1], p05[0])
    psi = np.arccos(np.clip(D[3] / r, -1.0, 1.0))
    T_flange_base = rigid_inverse(T)
    for q1 in (phi + psi + np.pi / 2, phi - psi + np.pi / 2):
        s1, c1 = np.sin(q1), np.cos(q1)
        c5 = (T[0, 3] * s1 - T[1, 3] * c1 - D[3]) / D[5]
        if abs(c5) > 1 + tol:
            continue
        for q5 in (np.arccos(np.clip(c5, -1, 1)), -np.arccos(np.clip(c5, -1, 1))):
            s5 = np.sin(q5)
            if abs(s5) < 1e-10:
                q6 = 0.0  # wrist singularity: q4 and q6 are coupled; any split works
            else:
                X, Y = T_flange_base[:, 0], T_flange_base[:, 1]
                q6 = np.arctan2((-X[1] * s1 + Y[1] * c1) / s5, (X[0] * s1 - Y[0] * c1) / s5)
            T14 = rigid_inverse(dh(0, q1)) @ T @ rigid_inverse(dh(4, q5) @ dh(5, q6))
            p13 = T14 @ np.array([0.0, -D[3], 0.0, 1.0])
            p13 = p13[:3]
            n13 = np.linalg.norm(p13[:2])
            c3 = (n13 ** 2 - A[1] ** 2 - A[2] ** 2) / (2 * A[1] * A[2])
            if abs(c3) > 1 + tol:
                continue
            for q3 in (np.arccos(np.clip(c3, -1, 1)), -np.arccos(np.clip(c3, -1, 1))):
                q2 = -np.arctan2(p13[1], -p13[0]) + np.arcsin(np.clip(A[2] * np.sin(q3) / n13, -1, 1))
                T34 = rigid_inverse(dh(1, q2) @ dh(2, q3)) @ T14
                q4 = np.arctan2(T34[1, 0], T34[0, 0])
                solutions.append(np.array([_wrap(v) for v in (q1, q2, q3, q4, q5, q6)]))
    return solutions


def ik_nearest(X_base_flange: np.ndarray, q_near) -> np.ndarray | None:
    """The solution closest to q_near, each joint taken in the 2π turn nearest to it within the ±360° limits."""
    q_near = np.asarray(q_near, float)
    best, best_cost = None, np.inf
    for q in ik(X_base_flange):
        q = q + 2 * np.pi * np.round((q_near - q) / (2 * np.pi))
        q = np.where(q > JOINT_LIMIT_RAD, q - 2 * np.pi, q)
        q = np.where(q < -JOINT_LIMIT_RAD, q + 2 * np.pi, q)
        cost = float(np.sum(((q - q_near) * np.array([2, 2, 1.5, 1, 1, 1])) ** 2))
        if cost < best_cost:
            best, best_cost = q, cost
    return best
