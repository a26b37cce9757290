// Marker pose from its four corners (pure JS, no GL; harness/markers_pose.py is its twin).
//
// OpenCV's conventions (cv2.solvePnP with SOLVEPNP_IPPE_SQUARE): the marker's frame has its
// origin at the marker's centre, x to its right, y up, z out of its face; its corners, from
// its own top-left clockwise on the page, are (−s/2, s/2, 0), (s/2, s/2, 0), (s/2, −s/2, 0),
// (−s/2, −s/2, 0) for side s. The camera is a pinhole (fx, fy, cx, cy), pixel centres at
// integers, y down; `rotation` (row-major 3×3) and `translation` take marker coordinates to
// camera coordinates (x right, y down, z forward).
//
// Method: the plane-to-image homography of the four corners (in normalised coordinates)
// gives [r1 r2 t] up to scale (homography decomposition); the rotation is the nearest proper
// rotation to [r1 r2 r1×r2]; then Levenberg–Marquardt on the pixel reprojection error over
// the six pose parameters refines it, from that start and from its mirror image (IPPE's
// second solution), keeping the better. The same operations in the same order every time: deterministic.

/** The marker's corners in its own frame, for side `size`. */
export function markerObjectPoints(size) {
  const h = size / 2;
  return [[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]];
}

/** Solves A x = b (n×n, row arrays) by Gaussian elimination with partial pivoting. */
export function solveLinear(A, b) {
  const n = b.length;
  const M = A.map((row, i) => [...row, b[i]]);
  for (let c = 0; c < n; c++) {
    let p = c;
    for (let r = c + 1; r < n; r++) if (Math.abs(M[r][c]) > Math.abs(M[p][c])) p = r;
    if (M[p][c] === 0) return null;
    [M[c], M[p]] = [M[p], M[c]];
    for (let r = c + 1; r < n; r++) {
      const f = M[r][c] / M[c][c];
      for (let k = c; k <= n; k++) M[r][k] -= f * M[c][k];
    }
  }
  const x = new Array(n).fill(0);
  for (let r = n - 1; r >= 0; r--) {
    let s = M[r][n];
    for (let k = r + 1; k < n; k++) s -= M[r][k] * x[k];
    x[r] = s / M[r][r];
  }
  return x;
}

/** The homography (3×3, h33 = 1) taking the 2-D points `from` to `to` (four each). */
export function homography(from, to) {
  const A = [];
  const b = [];
  for (let i = 0; i < 4; i++) {
    const [x, y] = from[i];
    const [u, v] = to[i];
    A.push([x, y, 1, 0, 0, 0, -u * x, -u * y]);
    b.push(u);
    A.push([0, 0, 0, x, y, 1, -v * x, -v * y]);
    b.push(v);
  }
  const h = solveLinear(A, b);
  if (!h) return null;
  return [[h[0], h[1], h[2]], [h[3], h[4], h[5]], [h[6], h[7], 1]];
}

const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
  a[0] * b[1] - a[1] * b[0]];
const norm = (a) => Math.hypot(a[0], a[1], a[2]);

/** The nearest rotation to m (polar decomposition by Newton's iteration R ← (R + R⁻ᵀ) / 2). */
export function nearestRotation(m) {
  // R⁻ᵀ = [b × c, c × a, a × b] / det (as rows) for R's rows a, b, c: inverse3 transposed,
  // written out on nine numbers (no arrays per iteration; the same operations).
  const r = Float64Array.of(...m[0], ...m[1], ...m[2]);
  for (let k = 0; k < 20; k++) {
    const [a0, a1, a2, b0, b1, b2, c0, c1, c2] = r;
    const x0 = b1 * c2 - b2 * c1; // b × c
    const x1 = b2 * c0 - b0 * c2;
    const x2 = b0 * c1 - b1 * c0;
    const y0 = c1 * a2 - c2 * a1; // c × a
    const y1 = c2 * a0 - c0 * a2;
    const y2 = c0 * a1 - c1 * a0;
    const z0 = a1 * b2 - a2 * b1; // a × b
    const z1 = a2 * b0 - a0 * b2;
    const z2 = a0 * b1 - a1 * b0;
    const det = a0 * x0 + a1 * x1 + a2 * x2;
    r[0] = 0.5 * (a0 + x0 / det);
    r[1] = 0.5 * (a1 + x1 / det);
    r[2] = 0.5 * (a2 + x2 / det);
    r[3] = 0.5 * (b0 + y0 / det);
    r[4] = 0.5 * (b1 + y1 / det);
    r[5] = 0.5 * (b2 + y2 / det);
    r[6] = 0.5 * (c0 + z0 / det);
    r[7] = 0.5 * (c1 + z1 / det);
    r[8] = 0.5 * (c2 + z2 / det);
  }
  return [[r[0], r[1], r[2]], [r[3], r[4], r[5]], [r[6], r[7], r[8]]];
}

/** Rodrigues: the rotation matrix of rotation vector w (angle |w| about w / |w|). */
export function rodrigues(w) {
  const theta = norm(w);
  if (theta < 1e-12) {
    return [[1, -w[2], w[1]], [w[2], 1, -w[0]], [-w[1], w[0], 1]];
  }
  const [x, y, z] = w.map((v) => v / theta);
  const c = Math.cos(theta);
  const s = Math.sin(theta);
  const C = 1 - c;
  return [
    [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
    [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
    [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
  ];
}

function mul3(a, b) {
  return [0, 1, 2].map((i) => [0, 1, 2].map((j) => a[i][0] * b[0][j] + a[i][1] * b[1][j] +
    a[i][2] * b[2][j]));
}

/** Pixel residuals (8, into `out`) of pose (R, t) for corners `image` of object points `object`. */
function residuals(R, t, object, image, cam, out = new Float64Array(8)) {
  for (let i = 0; i < 4; i++) {
    const o = object[i];
    const X = (R[0][0] * o[0] + R[0][1] * o[1] + R[0][2] * o[2]) + t[0];
    const Y = (R[1][0] * o[0] + R[1][1] * o[1] + R[1][2] * o[2]) + t[1];
    const Z = (R[2][0] * o[0] + R[2][1] * o[1] + R[2][2] * o[2]) + t[2];
    out[2 * i] = cam.fx * X / Z + cam.cx - image[i][0];
    out[2 * i + 1] = cam.fy * Y / Z + cam.cy - image[i][1];
  }
  return out;
}

function rms(r) {
  let s = 0;
  for (let i = 0; i < r.length; i++) s += r[i] * r[i];
  return Math.sqrt(s / (r.length / 2));
}

/**
 * Adds one residual's row of the Jacobian J = (p × d, d) to JᵀJ (6×6, row-major) and Jᵀr:
 * the normal equations of refine(), accumulated in place (no arrays per row).
 */
function accumulate(JtJ, Jtr, J, p0, p1, p2, d0, d1, d2, residual) {
  J[0] = p1 * d2 - p2 * d1;
  J[1] = p2 * d0 - p0 * d2;
  J[2] = p0 * d1 - p1 * d0;
  J[3] = d0;
  J[4] = d1;
  J[5] = d2;
  for (let a = 0; a < 6; a++) {
    Jtr[a] += J[a] * residual;
    for (let b = 0; b < 6; b++) JtJ[a * 6 + b] += J[a] * J[b];
  }
}

/**
 * Solves the 6×6 system A x = b in place (A row-major, 36; b, 6; x into `x`): solveLinear's
 * Gaussian elimination with partial pivoting, the same operations in the same order (so the
 * same bits), on typed arrays. Returns false when a pivot is 0.
 */
function solve6(A, b, x, M, rows) {
  const n = 6;
  const w = n + 1;
  for (let i = 0; i < n; i++) {
    for (let k = 0; k < n; k++) M[i * w + k] = A[i * n + k];
    M[i * w + n] = b[i];
    rows[i] = i * w; // row i of the (swapped) matrix starts at M[rows[i]]
  }
  for (let c = 0; c < n; c++) {
    let p = c;
    for (let r = c + 1; r < n; r++) {
      if (Math.abs(M[rows[r] + c]) > Math.abs(M[rows[p] + c])) p = r;
    }
    if (M[rows[p] + c] === 0) return false;
    const swap = rows[c];
    rows[c] = rows[p];
    rows[p] = swap;
    const pc = rows[c];
    for (let r = c + 1; r < n; r++) {
      const rr = rows[r];
      const f = M[rr + c] / M[pc + c];
      for (let k = c; k <= n; k++) M[rr + k] -= f * M[pc + k];
    }
  }
  for (let r = n - 1; r >= 0; r--) {
    const rr = rows[r];
    let s = M[rr + n];
    for (let k = r + 1; k < n; k++) s -= M[rr + k] * x[k];
    x[r] = s / M[rr + r];
  }
  return true;
}

/** The initial pose from the homography: R, t with the marker in front of the camera. */
function homographyPose(object, image, cam) {
  const normalised = image.map(([u, v]) => [(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy]);
  const H = homography(object.map((p) => [p[0], p[1]]), normalised);
  if (!H) return null;
  const h1 = [H[0][0], H[1][0], H[2][0]];
  const h2 = [H[0][1], H[1][1], H[2][1]];
  const h3 = [H[0][2], H[1][2], H[2][2]];
  let scale = 2 / (norm(h1) + norm(h2));
  if (h3[2] * scale < 0) scale = -scale; // the marker lies in front of the camera (z > 0)
  const r1 = h1.map((v) => v * scale);
  const r2 = h2.map((v) => v * scale);
  const r3 = cross(r1, r2);
  const R = nearestRotation([0, 1, 2].map((i) => [r1[i], r2[i], r3[i]]));
  return { R, t: h3.map((v) => v * scale) };
}

/**
 * Levenberg–Marquardt (Gauss–Newton, damped when a step does not lower the error) on the
 * pixel reprojection error: R ← exp([δ]×) R, t ← t + δt.
 */
function refine(R, t, object, corners, cam, iterations) {
  // The module's scratch arrays (pose is synchronous: one refinement at a time); the loop
  // allocates only the candidate pose R2, t2.
  const { JtJ, Jtr, J, b, step, M, rows, normal } = scratch;
  let r = residuals(R, t, object, corners, cam, scratch.r);
  let r2 = scratch.r2;
  let damping = 1e-3;
  let stale = true; // R, t moved: the normal equations are computed anew
  for (let it = 0; it < iterations; it++) {
    // J = ∂(projection)/∂(δ, t): ∂X/∂δ = −[R P]×, so a row d · (−[p]×) is p × d. A step
    // that was refused left R, t and r as they were: so are JᵀJ and Jᵀr, only the damping
    // differs (the same numbers as computing them again).
    if (stale) normalEquations(R, t, object, r, cam, normal, Jtr, J);
    stale = false;
    JtJ.set(normal);
    for (let i = 0; i < 6; i++) {
      JtJ[i * 7] *= 1 + damping; // the diagonal, damped
      b[i] = -Jtr[i];
    }
    if (!solve6(JtJ, b, step, M, rows)) break;
    const R2 = rotated(step[0], step[1], step[2], R);
    const t2 = [t[0] + step[3], t[1] + step[4], t[2] + step[5]];
    residuals(R2, t2, object, corners, cam, r2);
    if (!(rms(r2) < rms(r))) { // no better: damp the step and try again
      damping *= 10;
      if (damping > 1e8) break;
      continue;
    }
    damping = Math.max(damping / 10, 1e-9);
    R = R2;
    t = t2;
    const kept = r;
    r = r2;
    r2 = kept;
    stale = true;
    if (Math.hypot(step[0], step[1], step[2], step[3], step[4], step[5]) < 1e-12) break;
  }
  return { R, t, error: rms(r) };
}

/** Scratch arrays of refine(); normal: JᵀJ of the current pose, kept while it stays. */
const scratch = {
  r: new Float64Array(8), r2: new Float64Array(8), JtJ: new Float64Array(36),
  Jtr: new Float64Array(6), J: new Float64Array(6), b: new Float64Array(6),
  step: new Float64Array(6), M: new Float64Array(42), rows: new Int32Array(6),
  normal: new Float64Array(36),
};

/**
 * mul3(rodrigues([w0, w1, w2]), R) written out on scalars: the same operations in the same
 * order (so the same bits), without the intermediate arrays.
 */
function rotated(w0, w1, w2, R) {
  const theta = Math.hypot(w0, w1, w2);
  let k00 = 1; let k01 = -w2; let k02 = w1;
  let k10 = w2; let k11 = 1; let k12 = -w0;
  let k20 = -w1; let k21 = w0; let k22 = 1;
  if (!(theta < 1e-12)) {
    const x = w0 / theta;
    const y = w1 / theta;
    const z = w2 / theta;
    const c = Math.cos(theta);
    const s = Math.sin(theta);
    const C = 1 - c;
    k00 = c + x * x * C; k01 = x * y * C - z * s; k02 = x * z * C + y * s;
    k10 = y * x * C + z * s; k11 = c + y * y * C; k12 = y * z * C - x * s;
    k20 = z * x * C - y * s; k21 = z * y * C + x * s; k22 = c + z * z * C;
  }
  const [a, b, d] = R; // (K R)[i][j] = K[i][0] R[0][j] + K[i][1] R[1][j] + K[i][2] R[2][j]
  return [
    [k00 * a[0] + k01 * b[0] + k02 * d[0], k00 * a[1] + k01 * b[1] + k02 * d[1],
      k00 * a[2] + k01 * b[2] + k02 * d[2]],
    [k10 * a[0] + k11 * b[0] + k12 * d[0], k10 * a[1] + k11 * b[1] + k12 * d[1],
      k10 * a[2] + k11 * b[2] + k12 * d[2]],
    [k20 * a[0] + k21 * b[0] + k22 * d[0], k20 * a[1] + k21 * b[1] + k22 * d[1],
      k20 * a[2] + k21 * b[2] + k22 * d[2]],
  ];
}

/** JᵀJ (into `JtJ`, 36) and Jᵀr (into `Jtr`, 6) of pose (R, t) with residuals `r`. */
function normalEquations(R, t, object, r, cam, JtJ, Jtr, J) {
    JtJ.fill(0);
    Jtr.fill(0);
    for (let i = 0; i < 4; i++) {
      const o = object[i];
      const p0 = R[0][0] * o[0] + R[0][1] * o[1] + R[0][2] * o[2];
      const p1 = R[1][0] * o[0] + R[1][1] * o[1] + R[1][2] * o[2];
      const p2 = R[2][0] * o[0] + R[2][1] * o[1] + R[2][2] * o[2];
      const X = p0 + t[0];
      const Y = p1 + t[1];
      const Z = p2 + t[2];
      accumulate(JtJ, Jtr, J, p0, p1, p2, cam.fx / Z, 0, -cam.fx * X / (Z * Z), r[2 * i]);
      accumulate(JtJ, Jtr, J, p0, p1, p2, 0, cam.fy / Z, -cam.fy * Y / (Z * Z), r[2 * i + 1]);
    }
}

/** The shortest rotation taking unit vector a to unit vector b. */
function align(a, b) {
  const v = cross(a, b);
  const c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  if (norm(v) < 1e-12) return [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
  const K = [[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]];
  const K2 = mul3(K, K);
  return [0, 1, 2].map((i) => [0, 1, 2].map((j) => (i === j ? 1 : 0) + K[i][j] +
    K2[i][j] / (1 + c)));
}

/**
 * The pose of a square marker of side `size` whose corners (marker's top-left first,
 * clockwise on the page: [[x, y] × 4], pixels) were seen by camera {fx, fy, cx, cy}.
 * A plane seen in perspective has two poses that fit its corners nearly as well (its normal
 * mirrored about the line of sight: IPPE's two solutions); both are refined and the one with
 * the smaller reprojection error is kept (ties: the homography's own).
 * Returns {rotation: 9 numbers row-major, translation: 3, reprojection: RMS px} or null.
 */
export function markerPose(corners, size, cam, iterations = 30) {
  const object = markerObjectPoints(size);
  const start = homographyPose(object, corners, cam);
  if (!start) return null;
  const { R, t } = start;
  const n = [R[0][2], R[1][2], R[2][2]];
  const tn = norm(t);
  const v = t.map((x) => x / tn);
  const nv = n[0] * v[0] + n[1] * v[1] + n[2] * v[2];
  const mirrored = v.map((x, i) => 2 * nv * x - n[i]);
  const best = refine(R, t, object, corners, cam, iterations);
  const other = refine(mul3(align(n, mirrored), R), t, object, corners, cam, iterations);
  const pick = other.error < best.error ? other : best;
  return { rotation: pick.R.flat(), translation: pick.t, reprojection: pick.error };
}
