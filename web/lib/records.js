// The records `detect()` returns: one row of SEGMENT_FIELDS per segment, read back from the
// line list's three planes (stage 5). Pure functions, no WebGL.

/** The columns of one segment record in `detect().segments` (stride = their count). */
export const SEGMENT_FIELDS = Object.freeze([
  'x1', 'y1', 'x2', 'y2', // endpoints, pixels, pixel centres at integers, y down
  'length', // |p2 - p1|, pixels
  'angle', // direction p1 → p2 in degrees [0, 360), y down; the bright side is on its left
  'bin', // layer of the line segment map the segment was found in
  'score', // length × mean contrast / 255: the ranking
  'contrast', // mean luma difference across the line (bright minus dark side)
  'polarity', // +1 when angle < 180°, else -1: the two sides of a thin bar differ
  'atoms', // number of line atoms in the run
  'rms', // root-mean-square distance of the atoms from the fitted line, pixels
]);

/**
 * Interleaves the three output planes (ends, shape, extra: four floats per entry each) into
 * records of SEGMENT_FIELDS, dropping the merged-away pieces (written as zero length by
 * merge.out).
 */
export function interleave(planes, count) {
  const stride = SEGMENT_FIELDS.length;
  const segments = new Float32Array(count * stride);
  let kept = 0;
  for (let i = 0; i < count; i++) {
    if (planes[1][i * 4] <= 0) continue; // length
    for (let p = 0; p < 3; p++) {
      for (let c = 0; c < 4; c++) segments[kept * stride + p * 4 + c] = planes[p][i * 4 + c];
    }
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
