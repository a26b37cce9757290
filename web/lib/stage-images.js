// readStage(): the last frame's intermediate textures decoded into image space, as
// harness/reference/ has them (tests, debug). Slow and synchronous, never on a frame's path.

import { readTexture } from './gl.js';
import { INDEX_BIN_BITS, NODE_SHIFT, NODE_WIDTH } from './passes.js';
import { unpackPair } from './tables.js';

/** A four-pixels-per-texel texture (packed.glsl) in image space, `decode(v)` per pixel. */
function unpackQuarter(gl, tex, { width, height }, decode) {
  const packed = readTexture(gl, tex);
  const out = new Int32Array(width * height * 4);
  for (let y = 0; y < height; y++) {
    for (let x = 0; x < width; x++) {
      out.set(decode(packed[(y * tex.width + (x >> 2)) * 4 + (x & 3)]), (y * width + x) * 4);
    }
  }
  return out;
}

/** The index map: (node, bin, 0, 0) per pixel, (-1, -1) where there is no atom. */
export function indexImage(gl, index, size) {
  return unpackQuarter(gl, index, size, (v) =>
    [v >> INDEX_BIN_BITS, (v << (32 - INDEX_BIN_BITS)) >> (32 - INDEX_BIN_BITS), 0, 0]);
}

/** The gradient: (gx, gy, |g|², 0) per pixel. */
export function gradientImage(gl, gradient, size) {
  return unpackQuarter(gl, gradient, size, (v) => {
    const [high, low] = unpackPair(v);
    return [high, low, high * high + low * low, 0];
  });
}

/**
 * Node-list textures of the last frame mapped back to image space: 'links', 'scan.a0' …
 * 'scan.b1', and 'atoms' ((sub-pixel offset x, y, bin or -1, |g|) per pixel, from the node
 * geometry). `nodes`: the node list's textures; `scan`: the scan's result textures [a, b];
 * `atomCount`: the nodes the last frame filled.
 */
export function nodeImage(gl, name, { width, height }, { nodes, scan, atomCount }) {
  const n = atomCount;
  const rows = Math.max(1, Math.ceil(n / NODE_WIDTH));
  const read = (tex) => readTexture(gl, tex, 0, 0, NODE_WIDTH, rows);
  const node = read(nodes.nodes);
  // A node code is the address of its state's texel (nodeCode in nodes.glsl): row 2r + slot
  // of node row r, column c.
  const codeNode = (c) => (c >> (NODE_SHIFT + 1)) * NODE_WIDTH + (c & (NODE_WIDTH - 1));
  const pixelCode = (c) => {
    if (c < 0) return -1;
    const i = codeNode(c) * 4;
    return (node[i + 1] * width + node[i]) * 2 + ((c >> NODE_SHIFT) & 1);
  };
  const isA = name === 'scan.a0' || name === 'scan.a1';
  // The scan's state: slot s of row r of nodes is row 2r + s (codeTexel in nodes.glsl).
  const slotRows = (tex, slot) => {
    const both = readTexture(gl, tex, 0, 0, NODE_WIDTH, 2 * rows);
    const out = new Int32Array(NODE_WIDTH * rows * 4);
    const row = NODE_WIDTH * 4;
    for (let r = 0; r < rows; r++) {
      out.set(both.subarray((2 * r + slot) * row, (2 * r + slot + 1) * row), r * row);
    }
    return out;
  };
  let source;
  if (name.startsWith('scan.')) {
    source = slotRows(scan[name[5] === 'a' ? 0 : 1], Number(name[6]));
  } else {
    source = read(name === 'atoms' ? nodes.geometry : nodes[name]);
  }
  const out = name === 'atoms' ? new Float32Array(width * height * 4)
    : new Int32Array(width * height * 4);
  const empty = { links: [0, 0, -1, 0], a: [-1, -1, 0, 0],
    atoms: [0, 0, -1, 0] };
  const fill = isA ? empty.a : empty[name];
  if (fill) for (let i = 0; i < width * height; i++) out.set(fill, i * 4);
  for (let i = 0; i < n; i++) {
    const o = (node[i * 4 + 1] * width + node[i * 4]) * 4;
    const v = source.subarray(i * 4, i * 4 + 4);
    if (name === 'links') out.set([v[0], v[1], node[i * 4 + 2], 0], o);
    else if (name === 'atoms') out.set([v[0], v[1], node[i * 4 + 2], v[2]], o);
    else if (isA) out.set([pixelCode(v[0]), pixelCode(v[1]), v[2], v[3]], o);
    else out.set(v, o);
  }
  return out;
}
