// Integer tables shared by the passes, computed exactly as harness/reference/common.py computes
// them: angle-bin sector boundaries (fixed point) and each layer's ordered neighbour offsets.

export const FIXED_ONE = 16384;

/** Fixed-point unit vectors at angles j·Δ: angle bin j is the sector [B_j, B_j+1). */
export function sectorBoundaries(bins) {
  const out = [];
  const delta = (2 * Math.PI) / bins;
  for (let j = 0; j < bins; j++) {
    const a = j * delta;
    out.push([pyRound(Math.cos(a) * FIXED_ONE), pyRound(Math.sin(a) * FIXED_ONE)]);
  }
  return out;
}

/** Python's round(): half to even, so both sides agree on ties. */
function pyRound(x) {
  const r = Math.round(x);
  return Math.abs(x % 1) === 0.5 && r % 2 !== 0 ? r - 1 : r;
}

function roundTo9(x) {
  return Math.round(x * 1e9) / 1e9;
}

/** Padding offset: always outside the image, so it never links. */
export const FAR = 1 << 15;

/** The halves of a packed pair, sign-extended (unpack2 in packed.glsl). */
export function unpackPair(v) {
  return [v >> 16, (v << 16) >> 16];
}

/**
 * Per layer k (bins k and k+1, direction (k + 1)·Δ): the forward offsets in order of
 * preference. Ring 1: every neighbour less than 90° off the direction, axis steps first;
 * rings 2 .. gap+1 (the fill-in): the 2r+1 offsets nearest in angle. Padded with (FAR, FAR).
 */
export function layerOffsets(bins, gap) {
  const delta = 360 / bins;
  const layers = [];
  for (let k = 0; k < bins; k++) {
    const direction = (k + 1) * delta;
    const chosen = [];
    for (let r = 1; r <= gap + 1; r++) {
      let ring = [];
      for (let dy = -r; dy <= r; dy++) {
        for (let dx = -r; dx <= r; dx++) {
          if (Math.max(Math.abs(dx), Math.abs(dy)) === r) ring.push([dx, dy]);
        }
      }
      const key = ([dx, dy]) => {
        const a = Math.atan2(dy, dx) * (180 / Math.PI); // as math.degrees
        const d = Math.abs(mod(a - direction + 180, 360) - 180);
        return [roundTo9(d), (dy + r) * (2 * r + 1) + (dx + r)];
      };
      ring.sort((p, q) => {
        const [a0, a1] = key(p);
        const [b0, b1] = key(q);
        return a0 - b0 || a1 - b1;
      });
      if (r === 1) {
        ring = ring.filter((o) => key(o)[0] < 90 - 1e-6);
        const diagonal = ([dx, dy]) => (dx !== 0 && dy !== 0 ? 1 : 0);
        ring.sort((p, q) => diagonal(p) - diagonal(q)); // stable: keeps the angular order
      } else {
        ring = ring.slice(0, 2 * r + 1);
      }
      chosen.push(...ring);
    }
    layers.push(chosen);
  }
  const width = Math.max(...layers.map((l) => l.length));
  return layers.map((l) => l.concat(Array.from({ length: width - l.length }, () => [FAR, FAR])));
}

/** Python's % on floats: the result has the divisor's sign. */
function mod(a, n) {
  return a - n * Math.floor(a / n);
}

/**
 * Fixed-point doubled-angle vectors (cos 2φ, sin 2φ) of the bin centres φ = (j + 0.5)·Δ (the
 * layers' central-half limits, tested exactly on a run's doubled fitted axis in scan.last:
 * reference/common.py bin_axes) and float32 unit vectors of the layer directions (k + 1)·Δ.
 */
export function binVectors(bins) {
  const axes = [];
  const layers = [];
  const delta = (2 * Math.PI) / bins;
  for (let j = 0; j < bins; j++) {
    const a = 2.0 * (j + 0.5) * delta;
    const b = (j + 1.0) * ((2 * Math.PI) / bins);
    axes.push([pyRound(Math.cos(a) * FIXED_ONE), pyRound(Math.sin(a) * FIXED_ONE)]);
    layers.push([Math.fround(Math.cos(b)), Math.fround(Math.sin(b))]);
  }
  return { axes, layers };
}
