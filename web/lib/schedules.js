// The pointer-jumping schedules of the segmented scan (stage 4) and of the line list's merge
// (stage 5): how many jumps each pass makes. Pure functions; harness/reference/common.py has the
// same (scan_schedule, merge_schedule), and the float moments combine in the schedule's order,
// so parity needs the same schedule on both sides.

/** Jumps of a "leap" pass (scan.leap, scan.last): each multiplies the span a node holds by 9. */
export const LEAP_JUMPS = 8;
/**
 * Jumps of each pass of the merge's chains (mergeSchedule): most chains are a piece or two, so
 * a pass costs little more than its first jump, and two passes cover a list of 4096.
 */
export const MERGE_JUMPS = 64;
/** Passes of two jumps (span ×3) that the scan starts with, before its leaps. */
export const SCAN_DOUBLINGS = 3;

/**
 * The pointer-jumping schedule for chains of up to `length` elements: the jumps of each pass
 * (at least one pass). The first `doublings` passes jump twice (span ×3), the rest `leap`
 * times (LEAP_JUMPS: ×9), until the span covers `length`; the last pass always leaps (the
 * scan's, scan.last, also flags the segment starts). A jump costs little once the runs of a
 * whole 2×2 fragment group have ended (the loop stops: pointer_jump.glsl), so the passes where
 * most runs have ended leap: on the speed frame at 640×480, 42 % of the scan's 2×2 fragment
 * groups still hold an unfinished run after two passes, 18 % after three, 7 % after four.
 */
export function jumpSchedule(length, doublings, leap = LEAP_JUMPS) {
  const schedule = [];
  for (let covered = 1; covered < length || schedule.length === 0;) {
    const jumps = schedule.length < doublings ? 2 : leap;
    schedule.push(jumps);
    covered *= jumps + 1;
  }
  schedule[schedule.length - 1] = leap; // the last pass leaps (scan.last does)
  return schedule;
}

/** The merge's schedule for a list of `length` entries: passes of MERGE_JUMPS jumps. */
export function mergeSchedule(length) {
  return jumpSchedule(length, 0, MERGE_JUMPS);
}

/** The segmented scan's schedule: it covers any run of up to W + H atoms. */
export function scanSchedule(width, height) {
  return jumpSchedule(width + height, SCAN_DOUBLINGS);
}
