"""Closed-form forward and inverse kinematics of the UR5e arm (standard DH chain).

The chain is the one of :mod:`grop_drake.world.ur5e_dh`:
``X_{i-1,i}(q_i) = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, frame 0 is the arm base and frame 6 is
the tool flange. The gripper's tool centre point (TCP) is at ``flange * Tz(TCP_OFFSET)``.

The inverse kinematics is the standard analytic solution for UR-type arms (three parallel
shoulder/elbow/wrist-1 axes, Hawkins 2013) with its 8 branches
``(shoulder left/right) x (wrist up/down) x (elbow up/down)``: :func:`ik` for one pose (scalar
math, fastest for one pose), :func:`ik_batch` for many poses (numpy over poses x branches).

Singularities:
    * Shoulder singularity (wrist centre at distance ``d4`` from the base axis): the two shoulder
      branches coincide and are merged. Closer than ``d4`` (e.g. the wrist centre on the base
      axis) is unreachable for this arm (``d4 > 0``) and no solution is returned.
    * Wrist singularity (``q5 = 0`` or ``pi``, z6 parallel to the shoulder-lift axis): ``q6`` is
      free (only ``q2 + q3 + q4 +- q6`` is fixed); the two wrist branches collapse into one with
      ``q6 = q6_free`` (default 0), moved as little as needed to keep the elbow reachable.
    * Elbow fully stretched / folded: the two elbow branches coincide and are merged.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from grop_drake.world.ur5e_dh import ALPHA, Q_LOWER, Q_UPPER, A, D

#: Distance (m) from the flange to the gripper's tool centre point along flange z.
TCP_OFFSET = 0.19

_D1, _D4, _D5, _D6 = float(D[0]), float(D[3]), float(D[4]), float(D[5])
_A2, _A3 = float(A[1]), float(A[2])
_CA = np.cos(ALPHA)
_SA = np.sin(ALPHA)
# Exact zeros for the right-angle twists, so that fk is not polluted by cos(pi/2) = 6e-17.
_CA[np.abs(_CA) < 1e-12] = 0.0
_SA[np.abs(_SA) < 1e-12] = 0.0

#: Tolerance on acos/asin arguments beyond +-1 that is still accepted (clipped) as reachable.
_REACH_TOL = 1e-9
#: |sin(q5)| below which the wrist is treated as singular (q6 free).
_WRIST_SING_TOL = 1e-12
#: Max joint difference (rad) below which two solutions are considered duplicates.
_DUP_TOL = 1e-7

_EMPTY = np.zeros((0, 6))
_TWO_PI = 2.0 * np.pi
# Branch sign pattern, index = 4 * b_shoulder + 2 * b_wrist + b_elbow.
_ELBOW_SIGN = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
_WRIST_SIGN = np.array([1.0, -1.0, 1.0, -1.0])
_SHOULDER4 = np.array([True, True, False, False])
# Branch pairs (i, j), i < j, that differ in exactly one sign bit.
_PAIR_I, _PAIR_J = (
    np.array(v)
    for v in zip(*[(i, i ^ b) for b in (1, 2, 4) for i in range(8) if i < i ^ b], strict=True)
)
_PAIR_J_ONEHOT = np.eye(8)[_PAIR_J]  # (12, 8)
_A22 = _A2 * _A2 + _A3 * _A3
_K3 = 2.0 * _A2 * _A3
# Squared inner / outer radii of the annulus reachable by the origin of frame 3 (links 2, 3).
_R_IN2 = (abs(_A2) - abs(_A3)) ** 2
_R_OUT2 = (abs(_A2) + abs(_A3)) ** 2


def wrap_to_pi(q: np.ndarray) -> np.ndarray:
    """Wraps angles to the half-open interval (-pi, pi].

    Args:
        q: Angles (rad), any shape.

    Returns:
        The wrapped angles, same shape as ``q`` (angles already in range are unchanged).
    """
    q = np.asarray(q, dtype=float)
    inside = (q > -np.pi) & (q <= np.pi)  # leave these bit-exact
    return np.where(inside, q, np.pi - np.mod(np.pi - q, _TWO_PI))


def _dh_batch(q: np.ndarray, i: int) -> np.ndarray:
    """Returns the (n, 4, 4) DH transforms X_{i-1,i}(q) of joint ``i`` (0-based)."""
    n = q.shape[0]
    c, s = np.cos(q), np.sin(q)
    ca, sa = _CA[i], _SA[i]
    T = np.zeros((n, 4, 4))
    T[:, 0, 0] = c
    T[:, 0, 1] = -s * ca
    T[:, 0, 2] = s * sa
    T[:, 0, 3] = A[i] * c
    T[:, 1, 0] = s
    T[:, 1, 1] = c * ca
    T[:, 1, 2] = -c * sa
    T[:, 1, 3] = A[i] * s
    T[:, 2, 1] = sa
    T[:, 2, 2] = ca
    T[:, 2, 3] = D[i]
    T[:, 3, 3] = 1.0
    return T


def dh_transform(q: float, i: int) -> np.ndarray:
    """Returns the DH transform ``X_{i-1,i}(q)`` of joint ``i`` (0-based).

    Args:
        q: Joint angle (rad).
        i: Joint index in [0, 6).

    Returns:
        The (4, 4) homogeneous transform.
    """
    c, s = math.cos(q), math.sin(q)
    ca, sa = _CA[i], _SA[i]
    return np.array(
        [
            [c, -s * ca, s * sa, A[i] * c],
            [s, c * ca, -c * sa, A[i] * s],
            [0.0, sa, ca, D[i]],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def fk(q: np.ndarray) -> np.ndarray:
    """Forward kinematics of the flange.

    Args:
        q: (6,) joint angles (rad).

    Returns:
        X_0F, the (4, 4) pose of the flange (frame 6) in the arm base frame (frame 0).
    """
    q = np.asarray(q, dtype=float).reshape(6)
    T = dh_transform(q[0], 0)
    for i in range(1, 6):
        T = T @ dh_transform(q[i], i)
    return T


def fk_batch(Q: np.ndarray) -> np.ndarray:
    """Vectorized forward kinematics of the flange.

    Args:
        Q: (n, 6) joint angles (rad).

    Returns:
        (n, 4, 4) flange poses X_0F in the arm base frame.
    """
    Q = np.asarray(Q, dtype=float).reshape(-1, 6)
    T = _dh_batch(Q[:, 0], 0)
    for i in range(1, 6):
        T = T @ _dh_batch(Q[:, i], i)
    return T


def fk_tcp(q: np.ndarray, tcp_offset: float = TCP_OFFSET) -> np.ndarray:
    """Forward kinematics of the tool centre point ``flange * Tz(tcp_offset)``.

    Args:
        q: (6,) joint angles (rad).
        tcp_offset: Flange-to-TCP distance along flange z (m).

    Returns:
        X_0T, the (4, 4) TCP pose in the arm base frame.
    """
    T = fk(q)
    T[:3, 3] += tcp_offset * T[:3, 2]
    return T


def _dedupe(Q: np.ndarray) -> np.ndarray:
    """Removes rows that equal an earlier row (modulo 2 pi) within _DUP_TOL."""
    if Q.shape[0] < 2:
        return Q
    diff = np.abs(wrap_to_pi(Q[:, None, :] - Q[None, :, :])).max(axis=2)
    dup = np.triu(diff < _DUP_TOL, k=1).any(axis=0)
    return Q[~dup]


def _offsets(n_max: int) -> np.ndarray:
    """All (2 n_max + 1)^6 vectors of multiples of 2 pi with |k| <= n_max."""
    ks = range(-n_max, n_max + 1)
    return _TWO_PI * np.array(list(itertools.product(ks, repeat=6)), dtype=float)


# Un-shifted copy first, then by number of shifted joints.
_OFFSETS_1 = _offsets(1)[np.argsort(np.abs(_offsets(1)).sum(axis=1), kind="stable")]


def expand_branches(
    Q: np.ndarray, q_lower: np.ndarray = Q_LOWER, q_upper: np.ndarray = Q_UPPER
) -> np.ndarray:
    """Adds every 2 pi-shifted copy of each solution that lies within the joint limits.

    Args:
        Q: (k, 6) solutions with every joint in (-pi, pi].
        q_lower: (6,) lower joint limits (rad), >= -3 pi.
        q_upper: (6,) upper joint limits (rad), <= 3 pi.

    Returns:
        (m, 6) solutions within the limits (the originals first when they are within limits).
    """
    Q = np.asarray(Q, dtype=float).reshape(-1, 6)
    if Q.shape[0] == 0:
        return _EMPTY.copy()
    C = Q[:, None, :] + _OFFSETS_1[None, :, :]  # (k, 729, 6)
    ok = np.all((q_lower - 1e-12 <= C) & (q_upper + 1e-12 >= C), axis=2)
    return C[ok]


def _free_wrist_q234(q234_pref: float, u0: float, v0: float) -> float | None:
    """q2 + q3 + q4 at a wrist singularity: the feasible value closest to ``q234_pref``.

    With q5 in {0, pi} only q234 +- q6 is fixed by the orientation, and the origin of frame 4,
    ``(u0 - d5 sin q234, v0 + d5 cos q234)`` in frame-1 x-y, moves on a circle of radius d5 about
    the wrist centre ``(u0, v0)``. It must stay within the annulus reachable by links 2 and 3.

    Returns:
        The chosen q234, or None when no point of the circle is reachable.
    """
    rho = math.hypot(u0, v0)
    base = rho * rho + _D5 * _D5
    if rho < 1e-12:
        ok = _R_IN2 * (1 - _REACH_TOL) <= base <= _R_OUT2 * (1 + _REACH_TOL)
        return q234_pref if ok else None
    lo = (_R_IN2 - base) / (2.0 * _D5 * rho)
    hi = (_R_OUT2 - base) / (2.0 * _D5 * rho)
    if lo > 1.0 + _REACH_TOL or hi < -1.0 - _REACH_TOL:
        return None
    d_min = math.acos(max(-1.0, min(1.0, hi)))
    d_max = math.acos(max(-1.0, min(1.0, lo)))
    beta = math.atan2(-u0, v0)
    d = math.remainder(q234_pref - beta, _TWO_PI)
    return beta + math.copysign(min(max(abs(d), d_min), d_max), d)


def ik(
    X_0F: np.ndarray,
    all_branches: bool = False,
    q_lower: np.ndarray = Q_LOWER,
    q_upper: np.ndarray = Q_UPPER,
    q6_free: float = 0.0,
) -> np.ndarray:
    """Analytic inverse kinematics of the flange pose (up to 8 solutions).

    Scalar implementation: for a single pose the 8 branches are too few for numpy to pay off
    (about 10 us here versus about 60 us for the same algorithm on length-8 numpy arrays); use
    :func:`ik_batch` for many poses.

    Args:
        X_0F: (4, 4) desired flange pose in the arm base frame (rotation assumed orthonormal).
        all_branches: If True, also return the copies of each solution shifted by multiples of
            2 pi that stay within [q_lower, q_upper] (the (-pi, pi] originals are only kept if
            within limits). If False, every joint is wrapped to (-pi, pi] and limits are ignored.
        q_lower: (6,) lower joint limits, only used when ``all_branches`` is True.
        q_upper: (6,) upper joint limits, only used when ``all_branches`` is True.
        q6_free: Preferred q6 at a wrist singularity (|sin q5| < 1e-12), where q6 is free. It
            is moved as little as needed to keep the elbow reachable.

    Returns:
        (k, 6) joint solutions, k in [0, 8] when ``all_branches`` is False, ordered as
        (shoulder, wrist, elbow) sign branches; a (0, 6) array when the pose is unreachable.
        At a wrist singularity the two wrist branches collapse to one (q5 = 0 or pi). Never
        contains NaN.
    """
    rows = np.asarray(X_0F, dtype=float)[:3].tolist()
    (nx, ox, ax, px), (ny, oy, ay, py), (nz, oz, az, pz) = rows
    # Wrist centre (origin of frame 5).
    p5x = px - _D6 * ax
    p5y = py - _D6 * ay
    p5z = pz - _D6 * az
    r = math.hypot(p5x, p5y)
    if not r >= _D4 * (1.0 - _REACH_TOL):  # also rejects NaN input
        return _EMPTY.copy()
    sphi = _D4 / r
    degenerate = sphi >= 1.0 - _REACH_TOL
    psi = math.atan2(p5y, p5x)
    phi = math.asin(min(sphi, 1.0))
    v0 = p5z - _D1
    out = []
    for q1 in (psi + phi, psi + math.pi - phi):
        # Shoulder (q1): the wrist centre lies at distance d4 along z1 = (s1, -c1, 0).
        s1 = math.sin(q1)
        c1 = math.cos(q1)
        # Wrist 2 (q5): z1 expressed in frame 6 is (s5 c6, -s5 s6, c5) = (wx, wy, c5).
        c5 = s1 * ax - c1 * ay
        wx = s1 * nx - c1 * ny
        wy = s1 * ox - c1 * oy
        s5p = math.hypot(wx, wy)  # accurate |sin q5| also near the singularity
        u0 = c1 * p5x + s1 * p5y
        if s5p < _WRIST_SING_TOL:
            # Wrist singularity: z6 is parallel to z1, the orientation only fixes
            # theta = q234 + c5 q6, with x4 = c5 x6 for q6 = 0.
            c5 = 1.0 if c5 >= 0.0 else -1.0
            theta = math.atan2(c5 * nz, c5 * (c1 * nx + s1 * ny))
            q234 = _free_wrist_q234(theta - c5 * q6_free, u0, v0)
            if q234 is None:
                continue
            wrist = [(0.0 if c5 > 0.0 else math.pi, c5 * (theta - q234), q234)]
        else:
            wrist = []
            for s5 in (s5p, -s5p):
                q6 = math.atan2(-wy, wx) if s5 > 0.0 else math.atan2(wy, -wx)
                c6 = math.cos(q6)
                s6 = math.sin(q6)
                # q2 + q3 + q4 from the x-axis of frame 4: x4 = c5 c6 x6 - c5 s6 y6 - s5 z6.
                k1 = c5 * c6
                k2 = c5 * s6
                x4x = k1 * nx - k2 * ox - s5 * ax
                x4y = k1 * ny - k2 * oy - s5 * ay
                x4z = k1 * nz - k2 * oz - s5 * az
                wrist.append((math.atan2(s5, c5), q6, math.atan2(x4z, c1 * x4x + s1 * x4y)))
        for q5, q6, q234 in wrist:
            # Planar 2R problem (q2, q3) for the origin of frame 3 (== frame 4 in frame-1 x-y).
            u = u0 - _D5 * math.sin(q234)
            v = v0 + _D5 * math.cos(q234)
            c3 = (u * u + v * v - _A22) / _K3
            if abs(c3) > 1.0 + _REACH_TOL:
                continue
            if abs(c3) >= 1.0 - _REACH_TOL:
                degenerate = True
                c3 = max(-1.0, min(1.0, c3))
            s3p = math.sqrt(1.0 - c3 * c3)
            atan_uv = math.atan2(v, u)
            for s3 in (s3p, -s3p):
                q3 = math.atan2(s3, c3)
                q2 = atan_uv - math.atan2(_A3 * s3, _A2 + _A3 * c3)
                out.append((q1, q2, q3, q234 - q2 - q3, q5, q6))
    if not out:
        return _EMPTY.copy()
    Q = wrap_to_pi(np.array(out))
    if degenerate:
        Q = _dedupe(Q)
    if all_branches:
        return expand_branches(Q, q_lower, q_upper)
    return Q


def ik_batch(X_0F: np.ndarray, q6_free: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Vectorized analytic IK of many flange poses (numpy over poses x 8 branches).

    Same algorithm and branch order as :func:`ik` (``Q[i][valid[i]]`` equals ``ik(X_0F[i])``
    up to rounding); about 4 us per pose for large batches.

    Args:
        X_0F: (n, 4, 4) desired flange poses in the arm base frame.
        q6_free: Preferred q6 at a wrist singularity, see :func:`ik`.

    Returns:
        A pair ``(Q, valid)``: ``Q`` (n, 8, 6) solutions wrapped to (-pi, pi] (0 where invalid,
        never NaN) and ``valid`` (n, 8) bool, False for unreachable branches and for branches
        that duplicate an earlier one (singular configurations).
    """
    T = np.asarray(X_0F, dtype=float).reshape(-1, 4, 4)
    nx, ox, ax, px = (T[:, 0, j, None] for j in range(4))
    ny, oy, ay, py = (T[:, 1, j, None] for j in range(4))
    nz, oz, az, pz = (T[:, 2, j, None] for j in range(4))
    with np.errstate(invalid="ignore", divide="ignore"):
        p5x = px - _D6 * ax
        p5y = py - _D6 * ay
        p5z = pz - _D6 * az
        r = np.hypot(p5x, p5y)
        valid1 = r >= _D4 * (1.0 - _REACH_TOL)  # (n, 1), False for NaN
        sphi = np.where(valid1, _D4 / np.where(valid1, r, 1.0), 0.0)
        phi = np.arcsin(np.clip(sphi, 0.0, 1.0))
        psi = np.arctan2(p5y, p5x)
        # 4 (shoulder, wrist) combos.
        q1 = psi + np.where(_SHOULDER4, phi, np.pi - phi)  # (n, 4)
        s1 = np.sin(q1)
        c1 = np.cos(q1)
        c5 = s1 * ax - c1 * ay
        wx = s1 * nx - c1 * ny
        wy = s1 * ox - c1 * oy
        s5 = _WRIST_SIGN * np.hypot(wx, wy)
        q5 = np.arctan2(s5, c5)
        q6 = np.arctan2(-wy * _WRIST_SIGN, wx * _WRIST_SIGN)
        c6 = np.cos(q6)
        s6 = np.sin(q6)
        k1 = c5 * c6
        k2 = c5 * s6
        x4x = k1 * nx - k2 * ox - s5 * ax
        x4y = k1 * ny - k2 * oy - s5 * ay
        x4z = k1 * nz - k2 * oz - s5 * az
        q234 = np.arctan2(x4z, c1 * x4x + s1 * x4y)
        u0 = c1 * p5x + s1 * p5y
        v0 = np.broadcast_to(p5z - _D1, u0.shape)
        # Wrist singularity (see _free_wrist_q234), vectorized.
        sing = np.abs(s5) < _WRIST_SING_TOL
        if sing.any():
            c5s = np.where(c5 >= 0.0, 1.0, -1.0)
            theta = np.arctan2(c5s * nz, c5s * (c1 * nx + s1 * ny))
            pref = theta - c5s * q6_free
            rho = np.hypot(u0, v0)
            base = rho * rho + _D5 * _D5
            den = 2.0 * _D5 * np.maximum(rho, 1e-12)
            lo = np.where(rho < 1e-12, np.where(base >= _R_IN2, -1.0, 2.0), (_R_IN2 - base) / den)
            hi = np.where(rho < 1e-12, np.where(base <= _R_OUT2, 1.0, -2.0), (_R_OUT2 - base) / den)
            ok_s = (lo <= 1.0 + _REACH_TOL) & (hi >= -1.0 - _REACH_TOL)
            d_min = np.arccos(np.clip(hi, -1.0, 1.0))
            d_max = np.arccos(np.clip(lo, -1.0, 1.0))
            beta = np.arctan2(-u0, v0)
            d = wrap_to_pi(pref - beta)
            q234_s = beta + np.copysign(np.clip(np.abs(d), d_min, d_max), d)
            q234 = np.where(sing, q234_s, q234)
            q5 = np.where(sing, np.where(c5s > 0.0, 0.0, np.pi), q5)
            q6 = np.where(sing, c5s * (theta - q234_s), q6)
            valid1 = valid1 & (~sing | ok_s)
        u = u0 - _D5 * np.sin(q234)
        v = v0 + _D5 * np.cos(q234)
        c3 = (u * u + v * v - _A22) / _K3
        valid4 = valid1 & (np.abs(c3) <= 1.0 + _REACH_TOL)
        c3 = np.clip(np.where(valid4, c3, 1.0), -1.0, 1.0)
        # 8 branches, elbow sign innermost.
        c3 = np.repeat(c3, 2, axis=1)
        s3 = _ELBOW_SIGN * np.sqrt(1.0 - c3 * c3)
        q3 = np.arctan2(s3, c3)
        q2 = np.arctan2(np.repeat(v, 2, axis=1), np.repeat(u, 2, axis=1)) - np.arctan2(
            _A3 * s3, _A2 + _A3 * c3
        )
        q234 = np.repeat(q234, 2, axis=1)
        Q = np.stack(
            [
                np.repeat(q1, 2, axis=1),
                q2,
                q3,
                q234 - q2 - q3,
                np.repeat(q5, 2, axis=1),
                np.repeat(q6, 2, axis=1),
            ],
            axis=2,
        )
    valid = np.repeat(valid4, 2, axis=1)
    Q = np.where(valid[:, :, None], wrap_to_pi(np.nan_to_num(Q)), 0.0)
    # Drop duplicates of an earlier valid branch. Singular poses only make branches that differ in
    # one sign (shoulder, wrist or elbow) coincide, so only those 12 pairs are compared.
    diff = np.abs(wrap_to_pi(Q[:, _PAIR_I] - Q[:, _PAIR_J])).max(axis=2)  # (n, 12)
    dup = (diff < _DUP_TOL) & valid[:, _PAIR_I] & valid[:, _PAIR_J]
    valid &= (dup.astype(float) @ _PAIR_J_ONEHOT) == 0.0
    return Q, valid


def top_down_pose(p_0T: np.ndarray, yaw: float, tcp_offset: float = TCP_OFFSET) -> np.ndarray:
    """Flange pose that puts the TCP at ``p_0T`` with the tool pointing straight down.

    Args:
        p_0T: (3,) TCP position in the arm base frame (m).
        yaw: Angle (rad) of the tool x-axis in the base x-y plane.
        tcp_offset: Flange-to-TCP distance along flange z (m).

    Returns:
        X_0F, the (4, 4) flange pose: z_F = -z_0, x_F = (cos yaw, sin yaw, 0).
    """
    c, s = math.cos(yaw), math.sin(yaw)
    x, y, z = (float(v) for v in np.asarray(p_0T, dtype=float).reshape(3))
    return np.array(
        [
            [c, s, 0.0, x],
            [s, -c, 0.0, y],
            [0.0, 0.0, -1.0, z + tcp_offset],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def ik_top_down(
    p_0T: np.ndarray,
    yaw: float,
    tcp_offset: float = TCP_OFFSET,
    all_branches: bool = False,
) -> np.ndarray:
    """IK solutions with the TCP at ``p_0T`` and the tool z-axis pointing along -z_0.

    For a vertical tool axis the yaw only changes q6, so whether ``p_0T`` is reachable does not
    depend on ``yaw``.

    Args:
        p_0T: (3,) TCP position in the arm base frame (m).
        yaw: Angle (rad) of the tool x-axis in the base x-y plane.
        tcp_offset: Flange-to-TCP distance along flange z (m).
        all_branches: See :func:`ik`.

    Returns:
        (k, 6) joint solutions (possibly empty), see :func:`ik`.
    """
    return ik(top_down_pose(p_0T, yaw, tcp_offset), all_branches=all_branches)


def top_down_yaw(p_0T: np.ndarray) -> float:
    """Natural yaw for a top-down grasp: tool x along the radial direction base axis -> target.

    Args:
        p_0T: (3,) TCP position in the arm base frame (m).

    Returns:
        ``atan2(y, x)`` of the target, 0 when it is on the base axis.
    """
    x, y = float(p_0T[0]), float(p_0T[1])
    if x == 0.0 and y == 0.0:
        return 0.0
    return math.atan2(y, x)


def select_solutions(
    Q: np.ndarray,
    q_ref: np.ndarray,
    q_lower: np.ndarray = Q_LOWER,
    q_upper: np.ndarray = Q_UPPER,
    weights: np.ndarray | None = None,
) -> np.ndarray:
    """Picks, per solution, the 2 pi-equivalent closest to ``q_ref`` within limits, and sorts.

    Each joint of each solution is replaced by the value ``q + 2 pi k`` (integer k) inside
    [q_lower, q_upper] that is closest to ``q_ref``; solutions for which some joint has no such
    value are dropped. The rest is sorted by the weighted distance
    ``sqrt(sum_i w_i (q_i - q_ref_i)^2)``.

    Args:
        Q: (k, 6) joint solutions.
        q_ref: (6,) reference configuration (e.g. the current one).
        q_lower: (6,) lower joint limits (rad).
        q_upper: (6,) upper joint limits (rad).
        weights: (6,) non-negative joint weights, ones if None.

    Returns:
        (m, 6) solutions within limits, closest to ``q_ref`` first.
    """
    Q = np.asarray(Q, dtype=float).reshape(-1, 6)
    if Q.shape[0] == 0:
        return _EMPTY.copy()
    q_ref = np.asarray(q_ref, dtype=float).reshape(6)
    q_lower = np.asarray(q_lower, dtype=float).reshape(6)
    q_upper = np.asarray(q_upper, dtype=float).reshape(6)
    w = np.ones(6) if weights is None else np.asarray(weights, dtype=float).reshape(6)
    Qw = wrap_to_pi(Q)
    # Candidate shifts that can possibly land within the limits.
    k_lo = int(math.floor((float(q_lower.min()) - math.pi) / _TWO_PI))
    k_hi = int(math.ceil((float(q_upper.max()) + math.pi) / _TWO_PI))
    ks = _TWO_PI * np.arange(k_lo, k_hi + 1, dtype=float)
    C = Qw[:, :, None] + ks[None, None, :]  # (k, 6, nk)
    lo = q_lower[None, :, None] - 1e-12
    hi = q_upper[None, :, None] + 1e-12
    inside = (lo <= C) & (hi >= C)
    dist = np.where(inside, np.abs(C - q_ref[None, :, None]), np.inf)
    best = np.argmin(dist, axis=2)  # (k, 6)
    feasible = np.all(np.isfinite(np.take_along_axis(dist, best[:, :, None], 2)[..., 0]), axis=1)
    S = np.take_along_axis(C, best[:, :, None], 2)[..., 0]
    S = np.clip(S[feasible], q_lower, q_upper)
    cost = np.sum(w * (S - q_ref) ** 2, axis=1)
    return S[np.argsort(cost, kind="stable")]
