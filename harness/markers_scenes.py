"""Synthetic marker scenes placed by a known camera pose, with exact ground truth.

A marker is its (n + 2)² cell grid (black border, code cells: 1 = white) on a white quiet
zone one cell wide, a square of side ``s`` in its own frame (OpenCV's: origin at the centre,
x right, y up, z out of its face) placed by a rotation and translation in front of a pinhole
camera. Every cell is projected exactly (a projected square is a convex quadrilateral) and
rendered by :func:`harness.synthetic.render_polygons` (4 × 4 supersampled), pixel centres at
integers. The cells come from :func:`harness.markers_dictionaries.load_dictionary`, or from
OpenCV's ``generateImageMarker`` (:func:`opencv_cells`) so the benchmark does not read our own
tables. Ground truth: each marker's id, its outer corners from its own top-left clockwise on
screen (OpenCV's order), rotation, translation, side in px and tilt.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .markers_dictionaries import load_dictionary
from .markers_pose import object_points, rodrigues
from .synthetic import degrade, gaussian_blur, render_polygons

OPENCV_DICTS = {
    "4X4_50": "DICT_4X4_50",
    "5X5_100": "DICT_5X5_100",
    "6X6_250": "DICT_6X6_250",
    "ARUCO_ORIGINAL": "DICT_ARUCO_ORIGINAL",
    "APRILTAG_36h11": "DICT_APRILTAG_36h11",
    "ARUCO_MIP_36h12": "DICT_ARUCO_MIP_36h12",
}


@dataclass
class Camera:
    fx: float
    fy: float
    cx: float
    cy: float

    def as_dict(self) -> dict[str, float]:
        return {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy}

    def project(self, R: np.ndarray, t: np.ndarray, pts: np.ndarray) -> np.ndarray:
        p = pts @ R.T + t
        return np.stack(
            [self.fx * p[:, 0] / p[:, 2] + self.cx, self.fy * p[:, 1] / p[:, 2] + self.cy], 1
        )


def default_camera(width: int = 640, height: int = 480, fov: float = 60.0) -> Camera:
    f = (width / 2) / np.tan(np.radians(fov) / 2)
    return Camera(f, f, (width - 1) / 2, (height - 1) / 2)


@dataclass
class MarkerTruth:
    id: int
    corners: np.ndarray  # (4, 2) from the marker's own top-left, clockwise on screen
    rotation: np.ndarray  # (3, 3) marker → camera
    translation: np.ndarray  # (3,)
    side: float  # shortest projected side, px
    tilt: float  # degrees between the marker's normal and the line of sight to its centre
    occluded: bool = False


@dataclass
class MarkerScene:
    name: str
    image: np.ndarray
    dictionary: str
    camera: Camera
    size: float
    markers: list[MarkerTruth] = field(default_factory=list)


def dictionary_cells(name: str, marker_id: int) -> np.ndarray:
    """(n + 2)² grid of a marker from our shipped table: border 0, code cells 1 = white."""
    bits = load_dictionary(name).bits[marker_id]
    n = bits.shape[0]
    grid = np.zeros((n + 2, n + 2), np.uint8)
    grid[1:-1, 1:-1] = bits
    return grid


def opencv_cells(name: str, marker_id: int) -> np.ndarray:
    """The same grid read off OpenCV's own rendering (``cv2.aruco.generateImageMarker``)."""
    import cv2

    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, OPENCV_DICTS[name]))
    cells = d.markerSize + 2
    px = 10
    image = cv2.aruco.generateImageMarker(d, marker_id, cells * px)
    centres = (np.arange(cells) * px + px // 2).astype(int)
    return (image[np.ix_(centres, centres)] > 127).astype(np.uint8)


def marker_polygons(
    cells: np.ndarray, camera: Camera, R: np.ndarray, t: np.ndarray, size: float
) -> tuple[list[tuple[np.ndarray, float]], np.ndarray]:
    """The polygons of one marker (quiet zone, black square, white cells) and its corners."""
    k = cells.shape[0]
    step = size / k
    h = size / 2

    def square(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
        # marker frame: x right, y up; (x0, y0) top-left → clockwise on the page
        pts = np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])
        return camera.project(R, t, pts)

    polys = [(square(-h - step, h + step, h + step, -h - step), 255.0), (square(-h, h, h, -h), 0.0)]
    for r in range(k):
        for c in range(k):
            if cells[r, c]:
                x0, y0 = -h + c * step, h - r * step
                polys.append((square(x0, y0, x0 + step, y0 - step), 255.0))
    corners = camera.project(R, t, object_points(size))
    return polys, corners


def pose_facing(
    camera: Camera,
    centre_px: tuple[float, float],
    side_px: float,
    tilt: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """A pose that puts a unit marker's centre at ``centre_px`` about ``side_px`` wide, its
    normal ``tilt`` degrees from the line of sight (about a random in-plane axis), rolled at
    random about its normal."""
    face = np.diag([1.0, -1.0, -1.0])  # marker z toward the camera, its y up on screen
    a = rng.uniform(0, 2 * np.pi)
    axis = np.array([np.cos(a), np.sin(a), 0.0])
    roll = rodrigues(np.array([0.0, 0.0, rng.uniform(0, 2 * np.pi)]))
    ray = np.array(
        [(centre_px[0] - camera.cx) / camera.fx, (centre_px[1] - camera.cy) / camera.fy, 1.0]
    )
    z = camera.fx / side_px  # a unit marker side_px wide at depth z (fronto-parallel)
    t = ray * z
    # tilt about the line of sight: the normal leans tilt° from the ray toward the camera
    look = -ray / np.linalg.norm(ray)
    base = _align(np.array([0.0, 0.0, -1.0]) @ np.eye(3), look)
    R = base @ face @ rodrigues(axis * np.radians(tilt)) @ roll
    return R, t


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation taking unit vector a to unit vector b (the shortest one)."""
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1 + c)


def tilt_of(R: np.ndarray, t: np.ndarray) -> float:
    normal = R[:, 2]  # marker z in the camera frame (toward the camera)
    look = -t / np.linalg.norm(t)
    return float(np.degrees(np.arccos(np.clip(normal @ look, -1, 1))))


def _sides(c: np.ndarray) -> float:
    e = np.roll(c, -1, axis=0) - c
    return float(np.hypot(e[:, 0], e[:, 1]).min())


def marker_scene(
    rng: np.random.Generator,
    dictionary: str = "4X4_50",
    *,
    width: int = 640,
    height: int = 480,
    count: int = 4,
    sides: tuple[float, float] = (20.0, 300.0),
    tilts: tuple[float, float] = (0.0, 75.0),
    clutter: int = 6,
    occlude: float = 0.0,
    uneven: float = 0.0,
    blur: float = 0.0,
    noise: float = 0.0,
    cells_of=dictionary_cells,
    camera: Camera | None = None,
    name: str = "markers",
) -> MarkerScene:
    """Up to ``count`` markers of distinct ids, sides log-uniform in ``sides`` px and tilts
    uniform in ``tilts`` degrees, placed where their quiet zones do not overlap; ``clutter``
    marker-free dark rectangles and bars; with probability ``occlude`` a gray bar across a
    marker's border; ``uneven`` the depth of a light gradient (0..1); then blur σ and noise σ."""
    camera = camera or default_camera(width, height)
    n_ids = len(load_dictionary(dictionary))
    ids = rng.permutation(n_ids)[:count]
    background = float(rng.integers(90, 170))
    polys: list[tuple[np.ndarray, float]] = []
    boxes: list[np.ndarray] = []
    truths: list[MarkerTruth] = []
    for marker_id in ids:
        for _try in range(30):
            side = float(np.exp(rng.uniform(np.log(sides[0]), np.log(sides[1]))))
            tilt = float(rng.uniform(*tilts))
            margin = side * 0.8 + 4
            if 2 * margin >= min(width, height):
                side = min(width, height) / 2.2
                margin = side * 0.8 + 4
            centre = (rng.uniform(margin, width - margin), rng.uniform(margin, height - margin))
            R, t = pose_facing(camera, centre, side, tilt, rng)
            cells = cells_of(dictionary, int(marker_id))
            mp, corners = marker_polygons(cells, camera, R, t, 1.0)
            zone = mp[0][0]
            lo, hi = zone.min(axis=0) - 3, zone.max(axis=0) + 3
            if lo.min() < 1 or hi[0] > width - 2 or hi[1] > height - 2:
                continue
            if any(np.all(lo < b[1]) and np.all(b[0] < hi) for b in boxes):
                continue
            boxes.append(np.array([lo, hi]))
            polys.extend(mp)
            truth = MarkerTruth(int(marker_id), corners, R, t, _sides(corners), tilt_of(R, t))
            if rng.random() < occlude:  # a bar across one side of the border
                k = int(rng.integers(0, 4))
                a, b = corners[k], corners[(k + 1) % 4]
                mid = a + (b - a) * rng.uniform(0.3, 0.7)
                d = (b - a) / np.linalg.norm(b - a)
                nrm = np.array([-d[1], d[0]])
                w = max(2.0, truth.side * 0.06)
                bar = np.array(
                    [
                        mid - d * w - nrm * w * 3,
                        mid + d * w - nrm * w * 3,
                        mid + d * w + nrm * w * 3,
                        mid - d * w + nrm * w * 3,
                    ]
                )
                polys.append((bar, float(rng.integers(120, 200))))
                truth.occluded = True
            truths.append(truth)
            break
    for _ in range(clutter):  # marker-free clutter: dark rectangles, bars, checker-like pairs
        for _try in range(20):
            c = rng.uniform([20, 20], [width - 20, height - 20])
            s = float(np.exp(rng.uniform(np.log(15), np.log(120))))
            aspect = rng.uniform(0.15, 1.0)
            a = rng.uniform(0, np.pi)
            u = np.array([np.cos(a), np.sin(a)])
            v = np.array([-u[1], u[0]])
            quad = np.array(
                [
                    c - u * s / 2 - v * s * aspect / 2,
                    c + u * s / 2 - v * s * aspect / 2,
                    c + u * s / 2 + v * s * aspect / 2,
                    c - u * s / 2 + v * s * aspect / 2,
                ]
            )
            lo, hi = quad.min(axis=0) - 4, quad.max(axis=0) + 4
            if lo.min() < 0 or hi[0] > width or hi[1] > height:
                continue
            if any(np.all(lo < b[1]) and np.all(b[0] < hi) for b in boxes):
                continue
            boxes.append(np.array([lo, hi]))
            polys.append((quad, float(rng.integers(0, 60))))
            break
    image = render_polygons(width, height, background, polys).astype(np.float64)
    if uneven > 0:  # a light gradient across the frame: gain from 1 - uneven to 1
        a = rng.uniform(0, 2 * np.pi)
        yy, xx = np.mgrid[0:height, 0:width]
        ramp = np.cos(a) * xx / width + np.sin(a) * yy / height
        ramp = (ramp - ramp.min()) / max(np.ptp(ramp), 1e-9)
        image = image * (1 - uneven * ramp)
    if blur > 0:
        image = gaussian_blur(image, blur)
    if noise > 0:
        image = image + rng.normal(0, noise, image.shape)
    out = np.clip(np.rint(image), 0, 255).astype(np.uint8)
    return MarkerScene(name, out, dictionary, camera, 1.0, truths)


def match_truth(
    truth: list[MarkerTruth], ids: np.ndarray, corners: np.ndarray
) -> tuple[list[int | None], list[int]]:
    """For each true marker, the index of the detection with its id whose corners lie nearest
    (mean corner distance under a third of its side), or None; and the detections matching
    no true marker (false ids)."""
    used: set[int] = set()
    found: list[int | None] = []
    for m in truth:
        best, best_d = None, m.side / 3
        for k in np.flatnonzero(np.asarray(ids) == m.id):
            if int(k) in used:
                continue
            d = float(np.linalg.norm(np.asarray(corners[k]) - m.corners, axis=1).mean())
            if d < best_d:
                best, best_d = int(k), d
        if best is not None:
            used.add(best)
        found.append(best)
    false = [k for k in range(len(ids)) if k not in used]
    return found, false


__all__ = [
    "Camera",
    "MarkerScene",
    "MarkerTruth",
    "default_camera",
    "degrade",
    "dictionary_cells",
    "marker_scene",
    "match_truth",
    "opencv_cells",
]
