// The records `detect()` returns: one row of SEGMENT_FIELDS per segment, read back from the
// line list's three planes (stage 5): (x1, y1, x2, y2), (length, angle, bin, score),
// (contrast, nfa, atoms, rms). Pure functions, no WebGL.

/** The columns of one segment record in `detect().segments` (stride = their count). */
export const SEGMENT_FIELDS = Object.freeze([
  'x1', 'y1', 'x2', 'y2', // endpoints, pixels, pixel centres at integers, y down
  'length', // |p2 - p1|, pixels
  'angle', // direction p1 → p2 in degrees [0, 360), y down; the bright side is on its left
  'bin', // layer of the line segment map the segment was found in
  'score', // the rank: (strength + ½ nfa × contrast / 255) × exp(-(rms / 0.75)²); higher first
  'contrast', // mean luma difference across the line (bright minus dark side)
  'polarity', // +1 when angle < 180°, else -1: the two sides of a thin bar differ
  'atoms', // number of line atoms in the run
  'rms', // root-mean-square distance of the atoms from the fitted line, pixels
  'nfa', // -log10 of the number of false alarms (LSD's): ≥ -logEpsilon; larger, less by chance
]);

const POLARITY = SEGMENT_FIELDS.indexOf('polarity');
const NFA = SEGMENT_FIELDS.indexOf('nfa');

/**
 * Interleaves the three output planes (ends, shape, extra: four floats per entry each) into
 * records of SEGMENT_FIELDS, dropping the merged-away pieces (written as zero length by
 * merge.out) and the entries the NFA test rejected. The extra plane's second channel holds
 * nfa (nfa.frag): it goes to its own field, and polarity, a function of the angle, is derived.
 */
export function interleave(planes, count) {
  const stride = SEGMENT_FIELDS.length;
  const segments = new Float32Array(count * stride);
  let kept = 0;
  for (let i = 0; i < count; i++) {
    if (planes[1][i * 4] <= 0) continue; // length
    const r = kept * stride;
    for (let p = 0; p < 3; p++) {
      for (let c = 0; c < 4; c++) segments[r + p * 4 + c] = planes[p][i * 4 + c];
    }
    segments[r + NFA] = planes[2][i * 4 + 1];
    segments[r + POLARITY] = planes[1][i * 4 + 1] < 180 ? 1 : -1; // angle
    kept += 1;
  }
  return kept === count ? segments : segments.slice(0, kept * stride);
}

/** The longest segment of records `segments` (0 when there are none). */
export function longestOf(segments) {
  let longest = 0;
  for (let k = 4; k < segments.length; k += SEGMENT_FIELDS.length) {
    longest = Math.max(longest, segments[k]);
  }
  return longest;
}
