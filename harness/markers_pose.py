"""Marker pose from its four corners, in NumPy: the twin of ``web/lib/pose.js``.

OpenCV's conventions (``cv2.solvePnP(..., cv2.SOLVEPNP_IPPE_SQUARE)``): the marker's frame has
its origin at its centre, x to its right, y up, z out of its face; its corners, from its own
top-left clockwise on the page, are (−s/2, s/2, 0), (s/2, s/2, 0), (s/2, −s/2, 0),
(−s/2, −s/2, 0). ``rotation`` and ``translation`` take marker coordinates to the camera's
(x right, y down, z forward); pixel centres at integers.

Method: the homography of the four corners in normalised coordinates gives [r1 r2 t] up to
scale; the nearest rotation to [r1 r2 r1×r2] and t, and that pose's mirror image about the
line of sight (IPPE's second solution), each start Levenberg–Marquardt on the pixel
reprojection error over the six pose parameters (R ← exp([δ]×) R); the better one is kept.
The JS twin finds the nearest rotation by Newton's polar iteration rather than an SVD: the
same matrix to rounding.
"""

from __future__ import annotations

import numpy as np


def object_points(size: float) -> np.ndarray:
    h = size / 2
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def rodrigues(w: np.ndarray) -> np.ndarray:
    theta = float(np.linalg.norm(w))
    if theta < 1e-12:
        return np.array([[1, -w[2], w[1]], [w[2], 1, -w[0]], [-w[1], w[0], 1]], float)
    k = np.asarray(w, float) / theta
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * (K @ K)


def _homography(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    A, b = [], []
    for (x, y), (u, v) in zip(src, dst, strict=True):
        A.append([x, y, 1, 0, 0, 0, -u * x, -u * y])
        b.append(u)
        A.append([0, 0, 0, x, y, 1, -v * x, -v * y])
        b.append(v)
    h = np.linalg.solve(np.array(A), np.array(b))
    return np.append(h, 1.0).reshape(3, 3)


def _project(R: np.ndarray, t: np.ndarray, obj: np.ndarray, cam: dict[str, float]) -> np.ndarray:
    p = obj @ R.T + t
    return np.stack(
        [cam["fx"] * p[:, 0] / p[:, 2] + cam["cx"], cam["fy"] * p[:, 1] / p[:, 2] + cam["cy"]],
        axis=1,
    )


def _rms(res: np.ndarray) -> float:
    return float(np.sqrt((res**2).sum() / len(res)))


def _refine(
    R: np.ndarray,
    t: np.ndarray,
    obj: np.ndarray,
    img: np.ndarray,
    cam: dict[str, float],
    iterations: int,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Levenberg–Marquardt (Gauss–Newton, damped when a step does not lower the error) on the
    pixel reprojection error, R ← exp([δ]×) R, t ← t + δt."""
    res = _project(R, t, obj, cam) - img
    damping = 1e-3
    for _ in range(iterations):
        JtJ = np.zeros((6, 6))
        Jtr = np.zeros(6)
        p_all = obj @ R.T
        for i in range(4):
            p = p_all[i]
            X, Y, Z = p + t
            du = np.array([cam["fx"] / Z, 0, -cam["fx"] * X / Z**2])
            dv = np.array([0, cam["fy"] / Z, -cam["fy"] * Y / Z**2])
            for d, r in ((du, res[i, 0]), (dv, res[i, 1])):
                J = np.concatenate([np.cross(p, d), d])
                JtJ += np.outer(J, J)
                Jtr += J * r
        A = JtJ + damping * np.diag(np.diag(JtJ))
        try:
            step = np.linalg.solve(A, -Jtr)
        except np.linalg.LinAlgError:
            break
        R2 = rodrigues(step[:3]) @ R
        t2 = t + step[3:]
        res2 = _project(R2, t2, obj, cam) - img
        if not _rms(res2) < _rms(res):
            damping *= 10
            if damping > 1e8:
                break
            continue
        damping = max(damping / 10, 1e-9)
        R, t, res = R2, t2, res2
        if np.linalg.norm(step) < 1e-12:
            break
    return R, t, _rms(res)


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The shortest rotation taking unit vector a to unit vector b."""
    v = np.cross(a, b)
    c = float(a @ b)
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3)
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1 + c)


def marker_pose(
    corners: np.ndarray, size: float, cam: dict[str, float], iterations: int = 30
) -> tuple[np.ndarray, np.ndarray, float]:
    """(rotation (3, 3), translation (3,), RMS reprojection px) of a marker of side ``size``
    seen at ``corners`` (4, 2) by camera ``cam`` {fx, fy, cx, cy}.

    A plane seen in perspective has two poses that fit its corners nearly as well (its normal
    mirrored about the line of sight: IPPE's two solutions); both are refined and the one with
    the smaller reprojection error is kept (ties: the homography's own)."""
    img = np.asarray(corners, float).reshape(4, 2)
    obj = object_points(size)
    norm = np.stack([(img[:, 0] - cam["cx"]) / cam["fx"], (img[:, 1] - cam["cy"]) / cam["fy"]], 1)
    H = _homography(obj[:, :2], norm)
    h1, h2, h3 = H[:, 0], H[:, 1], H[:, 2]
    scale = 2 / (np.linalg.norm(h1) + np.linalg.norm(h2))
    if h3[2] * scale < 0:
        scale = -scale
    r1, r2 = h1 * scale, h2 * scale
    M = np.stack([r1, r2, np.cross(r1, r2)], axis=1)
    U, _, Vt = np.linalg.svd(M)
    R = U @ np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    t = h3 * scale
    n = R[:, 2]
    v = t / np.linalg.norm(t)
    mirrored = 2 * (n @ v) * v - n
    best = _refine(R, t, obj, img, cam, iterations)
    other = _refine(_align(n, mirrored) @ R, t, obj, img, cam, iterations)
    return other if other[2] < best[2] else best
