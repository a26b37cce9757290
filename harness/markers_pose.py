"""Marker pose from its four corners, in NumPy: the twin of ``web/lib/pose.js``.

OpenCV's conventions (``cv2.solvePnP(..., cv2.SOLVEPNP_IPPE_SQUARE)``): the marker's frame has
its origin at its centre, x to its right, y up, z out of its face; its corners, from its own
top-left clockwise on the page, are (−s/2, s/2, 0), (s/2, s/2, 0), (s/2, −s/2, 0),
(−s/2, −s/2, 0). ``rotation`` and ``translation`` take marker coordinates to the camera's
(x right, y down, z forward); pixel centres at integers.

Method: the homography of the four corners in normalised coordinates gives [r1 r2 t] up to
scale; the nearest rotation to [r1 r2 r1×r2] (polar decomposition) and t start Gauss–Newton
on the pixel reprojection error over the six pose parameters (R ← exp([δ]×) R).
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


def marker_pose(
    corners: np.ndarray, size: float, cam: dict[str, float], iterations: int = 10
) -> tuple[np.ndarray, np.ndarray, float]:
    """(rotation (3, 3), translation (3,), RMS reprojection px) of a marker of side ``size``
    seen at ``corners`` (4, 2) by camera ``cam`` {fx, fy, cx, cy}."""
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
    res = _project(R, t, obj, cam) - img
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
        try:
            step = np.linalg.solve(JtJ, -Jtr)
        except np.linalg.LinAlgError:
            break
        R2 = rodrigues(step[:3]) @ R
        t2 = t + step[3:]
        res2 = _project(R2, t2, obj, cam) - img
        if _rms(res2) > _rms(res):
            break
        R, t, res = R2, t2, res2
        if np.linalg.norm(step) < 1e-12:
            break
    return R, t, _rms(res)
