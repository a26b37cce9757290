// Markers from the quadrilaterals: each quad of the quad list is read as a square fiducial
// marker on the GPU (one thread per quad: markers.decode samples its cell grid through the
// quad's homography, thresholds it by the quad's own border contrast and matches the code in
// all four rotations against a dictionary within a Hamming bound). The quad list is compact
// and it is on the CPU already (the quads are read back first: their count and corners), so
// only the decode's texels of those quads are read back, one integer texel each: no
// compaction pass, no count to wait for, no corners read twice. On the CPU, each marker's
// corners are its quad's turned to start at the marker's own top-left, the same marker found
// twice is reported once and, with a camera, each marker's pose is solved (pose.js).
// harness/markers_decode.py applies the same rules in NumPy.
//
//   quads.out (corners, ids) + frame → markers.decode → read back (the quads' texels)

import {
  createPass, createTarget, createTexture, deleteTarget, deleteTexture, fetchShader,
} from './gl.js';
import { defaultsOf, validateGroup } from './options.js';
import { markerPose } from './pose.js';

/** The dictionaries shipped in ./dictionaries/ (see its NOTICE), in the demo picker's order. */
export const MARKER_DICTIONARIES = Object.freeze([
  '4X4_50', '5X5_100', '6X6_250', 'ARUCO_ORIGINAL', 'APRILTAG_36h11', 'ARUCO_MIP_36h12',
]);

/**
 * Default numeric marker options (web/lib/options.schema.json's "markers" group holds them
 * with their limits and help). `maxHamming` -1 takes OpenCV's default bound: ⌊0.6 · the
 * dictionary's maxCorrectionBits⌋ (its errorCorrectionRate). While markers are searched, the
 * quad search uses the group's turn range, side length and corner reach, wide enough for a
 * square seen at a steep tilt.
 */
export const MARKER_DEFAULTS = defaultsOf('markers');

/**
 * Validated marker options: `{dictionary, size, camera, …MARKER_DEFAULTS}`. `dictionary` is a
 * name of MARKER_DICTIONARIES; `size` the marker's side (any unit: the translation comes in
 * it; default 1); `camera` {fx, fy, cx, cy} in pixels, or null for no pose.
 */
export function validateMarkerOptions(options = {}) {
  if (options === null || typeof options !== 'object') {
    throw new TypeError(`markerOptions must be an object, got ${options === null ? 'null' : typeof options}`);
  }
  const { dictionary = '4X4_50', size = 1, camera = null, ...rest } = options;
  if (!MARKER_DICTIONARIES.includes(dictionary)) {
    throw new RangeError(`marker option "dictionary": unknown dictionary ${JSON.stringify(dictionary)} (known: ${MARKER_DICTIONARIES.join(', ')})`);
  }
  if (typeof size !== 'number' || !Number.isFinite(size) || size <= 0) {
    throw new RangeError(`marker option "size" must be a positive number, got ${JSON.stringify(size)}`);
  }
  let cam = null;
  if (camera !== null) {
    if (typeof camera !== 'object') {
      throw new TypeError(`marker option "camera" must be {fx, fy, cx, cy}, got ${JSON.stringify(camera)}`);
    }
    for (const key of Object.keys(camera)) {
      if (!['fx', 'fy', 'cx', 'cy'].includes(key)) {
        throw new RangeError(`marker option "camera": unknown key "${key}" (known: fx, fy, cx, cy)`);
      }
    }
    for (const key of ['fx', 'fy', 'cx', 'cy']) {
      const v = camera[key];
      if (typeof v !== 'number' || !Number.isFinite(v) || (key[0] === 'f' && v <= 0)) {
        throw new RangeError(`marker option "camera.${key}" must be a ${key[0] === 'f' ? 'positive ' : ''}number, got ${JSON.stringify(v)}`);
      }
    }
    cam = { fx: camera.fx, fy: camera.fy, cx: camera.cx, cy: camera.cy };
  }
  return { dictionary, size, camera: cam, ...validateGroup('markers', rest) };
}

/** A camera guessed from a horizontal field of view (degrees) for a width×height frame. */
export function cameraFromFov(width, height, fovDegrees = 60) {
  const f = (width / 2) / Math.tan((fovDegrees * Math.PI) / 360);
  return { fx: f, fy: f, cx: (width - 1) / 2, cy: (height - 1) / 2 };
}

/** The four rotations of a code (hex string) as (lo, hi) 32-bit words each: OpenCV's order. */
export function codeRotations(hex, n) {
  const bits = [];
  const value = BigInt(`0x${hex}`);
  const total = n * n;
  for (let k = 0; k < total; k++) bits.push(Number((value >> BigInt(total - 1 - k)) & 1n));
  const out = [];
  let grid = bits;
  for (let r = 0; r < 4; r++) {
    let lo = 0;
    let hi = 0;
    for (let k = 0; k < total; k++) {
      const b = total - 1 - k;
      if (grid[k]) {
        if (b < 32) lo = (lo | (1 << b)) >>> 0; else hi = (hi | (1 << (b - 32))) >>> 0;
      }
    }
    out.push(lo, hi);
    // turn the grid a quarter counter-clockwise (numpy.rot90): new[i][j] = old[j][n-1-i]
    const next = new Array(total);
    for (let i = 0; i < n; i++) for (let j = 0; j < n; j++) next[i * n + j] = grid[j * n + (n - 1 - i)];
    grid = next;
  }
  return out;
}

const dictionaryCache = new Map();

/** Fetches a shipped dictionary's JSON (cached): {name, markerSize, maxCorrectionBits, codes}. */
export async function fetchDictionary(name) {
  if (!dictionaryCache.has(name)) {
    const url = new URL(`./dictionaries/${name}.json`, import.meta.url).href;
    dictionaryCache.set(name, fetch(url).then(async (response) => {
      if (!response.ok) throw new Error(`cannot load marker dictionary ${name}: HTTP ${response.status}`);
      return response.json();
    }).catch((error) => {
      dictionaryCache.delete(name);
      throw error;
    }));
  }
  return dictionaryCache.get(name);
}

/** Code cells per side of the shipped dictionaries: one decode program each (MARKER_SIZE). */
export const MARKER_SIZES = Object.freeze([4, 5, 6]);

export const MARKER_PASSES = [
  ...MARKER_SIZES.map((n) => ({ name: `markers.decode.${n}`,
    file: '6-primitives/markers/markers_decode.frag', defines: { MARKER_SIZE: n } })),
];

/**
 * The same marker found twice (two quads of one border): of markers whose centres lie within
 * a quarter of the smaller one's side (or half of it, for the same id), the one with the
 * fewest corrected bits is kept (ties: the larger, then the earlier). Returns kept indices in
 * list order.
 */
export function dedupeMarkers(corners, ids, hamming) {
  const n = ids.length;
  const centre = [];
  const side = [];
  for (let k = 0; k < n; k++) {
    const c = corners.subarray(k * 8, k * 8 + 8);
    centre.push([(c[0] + c[2] + c[4] + c[6]) / 4, (c[1] + c[3] + c[5] + c[7]) / 4]);
    let area = 0;
    for (let i = 0; i < 4; i++) {
      const j = (i + 1) % 4;
      area += c[2 * i] * c[2 * j + 1] - c[2 * j] * c[2 * i + 1];
    }
    side.push(Math.sqrt(Math.abs(area) / 2));
  }
  const order = [...Array(n).keys()].sort((a, b) => (hamming[a] - hamming[b]) ||
    (side[b] - side[a]) || (a - b));
  const kept = [];
  for (const k of order) {
    const twin = kept.some((j) => {
      const d = Math.hypot(centre[k][0] - centre[j][0], centre[k][1] - centre[j][1]);
      const s = Math.min(side[k], side[j]);
      return d < (ids[k] === ids[j] ? 0.5 : 0.25) * s;
    });
    if (!twin) kept.push(k);
  }
  return kept.sort((a, b) => a - b);
}

/** Creates the marker stage on a detector's context; resolves once its passes compiled. */
export async function createMarkerStage(gl) {
  const [sources, dictionaries] = await Promise.all([
    Promise.all(MARKER_PASSES.map((p) => fetchShader(p.file))),
    Promise.all(MARKER_DICTIONARIES.map(fetchDictionary)),
  ]);
  const passes = {};
  try {
    MARKER_PASSES.forEach((pass, i) => {
      passes[pass.name] = createPass(gl, { ...pass, ...sources[i] });
    });
  } catch (error) {
    Object.values(passes).forEach((p) => p.dispose());
    throw error;
  }
  const tables = new Map(); // dictionary name → {texture, size, count, maxCorrection}
  function table(name) {
    if (tables.has(name)) return tables.get(name);
    const d = dictionaries[MARKER_DICTIONARIES.indexOf(name)];
    const count = d.codes.length;
    const words = new Uint32Array(count * 8);
    d.codes.forEach((hex, m) => {
      const r = codeRotations(hex, d.markerSize);
      words.set(r.slice(0, 4), m * 4); // row 0: rotations 0, 1
      words.set(r.slice(4, 8), (count + m) * 4); // row 1: rotations 2, 3
    });
    const tex = createTexture(gl, `markers.dictionary.${name}`, count, 2, 'rgba32ui');
    gl.bindTexture(gl.TEXTURE_2D, tex.texture);
    gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, count, 2, gl.RGBA_INTEGER, gl.UNSIGNED_INT, words);
    gl.bindTexture(gl.TEXTURE_2D, null);
    const entry = { texture: tex, size: d.markerSize, count, maxCorrection: d.maxCorrectionBits };
    tables.set(name, entry);
    return entry;
  }

  let listed = null; // per quad-list capacity
  function ensureListed(capacity) {
    if (listed && listed.capacity === capacity) return;
    releaseListed();
    // markers.decode's own layout (decodeIndex in markers.glsl): 2 × 2 blocks of four
    // consecutive quads, up to 16 row pairs, as many column pairs as the capacity needs.
    const pairs = Math.min(16, Math.ceil(capacity / 4));
    const width = 2 * Math.ceil(capacity / (4 * pairs));
    const rows = 2 * pairs;
    const t = (name, format) => createTexture(gl, name, width, rows, format);
    const out = [t('markers.code', 'rgba32i')];
    listed = { capacity, width, rows, out,
      target: createTarget(gl, 'markers.decode', out) };
  }
  function releaseListed() {
    if (!listed) return;
    deleteTarget(gl, listed.target);
    listed.out.forEach((t) => deleteTexture(gl, t));
    listed = null;
  }

  /** The decode texel of quad-list index k (markers.glsl's decodeIndex, inverted). */
  function decodeTexel(k) {
    const pairs = listed.rows >> 1;
    const g = k >> 2;
    return [2 * Math.floor(g / pairs) + (k & 1), 2 * (g % pairs) + ((k >> 1) & 1)];
  }

  let last = null; // {opts, capacity} of the last run

  /**
   * Queues the decode for quad list `quads` ({c01, c23, ids} textures, `width` texels a row,
   * `rows` rows, `capacity` entries) of frame texture `frame`; nothing is read back.
   */
  function run(quads, frame, opts) {
    const d = table(opts.dictionary);
    ensureListed(quads.capacity);
    const maxHamming = opts.maxHamming >= 0 ? opts.maxHamming : Math.floor(d.maxCorrection * 0.6);
    const borderErrors = Math.floor(4 * (d.size + 1) * opts.borderErrorRate);
    passes[`markers.decode.${d.size}`].run(listed.target, {
      u_c01: quads.c01, u_c23: quads.c23, u_ids: quads.ids, u_frame: frame,
      u_dictionary: d.texture,
    }, { u_outWidth: quads.width, u_decodeRows: listed.rows, u_capacity: quads.capacity,
      u_dictionarySize: d.count,
      u_maxHamming: maxHamming, u_borderErrors: borderErrors,
      u_maxUncertain: Math.floor(d.size * d.size * opts.uncertainRate),
      u_minContrast: opts.minContrast, u_maxAspect: opts.maxAspect });
    last = { opts, capacity: quads.capacity, maxHamming };
  }

  /** The decode target's w × h lower-left texels (its one integer attachment). */
  function readBlock(w, h) {
    const out = new Int32Array(w * h * 4);
    if (w * h === 0) return out;
    gl.bindFramebuffer(gl.FRAMEBUFFER, listed.target.framebuffer);
    gl.readPixels(0, 0, w, h, gl.RGBA_INTEGER, gl.INT, out);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    return out;
  }

  /**
   * Reads the last run's markers back (synchronously): {count, dictionary, ids, corners
   * (8 floats each, the marker's own top-left first, clockwise on screen), hamming, quads (the
   * quad-list index of each), and with a camera rotation (9 each, row-major), translation (3
   * each), reprojection (RMS px)}. `quads` is the quad list as read back: {count, c01, c23
   * (4 floats a quad each, in quad-list order: corners clockwise on screen), rank (the order
   * each quad-list entry is reported in)}.
   */
  function read({ count: quadCount, c01, c23, rank: quadRank }) {
    // the block of decode texels that holds quads 0 … quadCount - 1: whole row pairs
    // (column pair by column pair) once a column pair is full, else the first rows of one
    const groups = Math.ceil(quadCount / 4);
    const pairs = listed.rows >> 1;
    const w = 2 * Math.ceil(groups / pairs);
    const h = 2 * Math.min(groups, pairs);
    const info = readBlock(w, h);
    const found = [];
    for (let k = 0; k < quadCount; k++) {
      const [x, y] = decodeTexel(k);
      const texel = y * w + x;
      if (info[texel * 4] >= 0) found.push(texel);
    }
    const n = found.length;
    const corners = new Float32Array(n * 8);
    const ids = new Int32Array(n);
    const hamming = new Int32Array(n);
    const quad = new Int32Array(n);
    found.forEach((texel, k) => {
      const q = info[texel * 4 + 2];
      // A code read with rotation r (the grid turned r quarter turns counter-clockwise, as
      // OpenCV's bytesList holds it) has the marker's own top-left at the quad's corner
      // (4 − r) mod 4: the corners are turned so the first is the marker's top-left,
      // clockwise on screen (OpenCV's order).
      const first = (4 - info[texel * 4 + 3]) & 3;
      for (let j = 0; j < 4; j++) {
        const m = (first + j) & 3;
        const from = m < 2 ? c01 : c23;
        corners[k * 8 + 2 * j] = from[q * 4 + (m & 1) * 2];
        corners[k * 8 + 2 * j + 1] = from[q * 4 + (m & 1) * 2 + 1];
      }
      ids[k] = info[texel * 4];
      hamming[k] = info[texel * 4 + 1];
      quad[k] = quadRank[q];
    });
    // found is in quad-list order; report in the order the quads are reported in
    const order = [...Array(n).keys()].sort((a, b) => quad[a] - quad[b]);
    const sorted = { corners: new Float32Array(n * 8), ids: new Int32Array(n),
      hamming: new Int32Array(n), quads: new Int32Array(n) };
    order.forEach((k, i) => {
      sorted.corners.set(corners.subarray(k * 8, k * 8 + 8), i * 8);
      sorted.ids[i] = ids[k];
      sorted.hamming[i] = hamming[k];
      sorted.quads[i] = quad[k];
    });
    const kept = dedupeMarkers(sorted.corners, sorted.ids, sorted.hamming);
    const m = kept.length;
    const out = { count: m, dictionary: last.opts.dictionary, maxHamming: last.maxHamming,
      ids: new Int32Array(m), corners: new Float32Array(m * 8), hamming: new Int32Array(m),
      quads: new Int32Array(m) };
    kept.forEach((k, i) => {
      out.ids[i] = sorted.ids[k];
      out.hamming[i] = sorted.hamming[k];
      out.quads[i] = sorted.quads[k];
      out.corners.set(sorted.corners.subarray(k * 8, k * 8 + 8), i * 8);
    });
    if (last.opts.camera) {
      out.rotation = new Float64Array(m * 9);
      out.translation = new Float64Array(m * 3);
      out.reprojection = new Float64Array(m);
      for (let i = 0; i < m; i++) {
        const c = out.corners;
        const pts = [0, 1, 2, 3].map((j) => [c[i * 8 + 2 * j], c[i * 8 + 2 * j + 1]]);
        const pose = markerPose(pts, last.opts.size, last.opts.camera);
        if (!pose) {
          out.rotation.fill(NaN, i * 9, i * 9 + 9);
          out.translation.fill(NaN, i * 3, i * 3 + 3);
          out.reprojection[i] = NaN;
          continue;
        }
        out.rotation.set(pose.rotation, i * 9);
        out.translation.set(pose.translation, i * 3);
        out.reprojection[i] = pose.reprojection;
      }
    }
    return out;
  }

  return {
    run,
    read,
    get textures() {
      return listed ? { code: listed.out[0] } : {};
    },
    dispose() {
      releaseListed();
      tables.forEach((t) => deleteTexture(gl, t.texture));
      tables.clear();
      Object.values(passes).forEach((p) => p.dispose());
    },
  };
}
