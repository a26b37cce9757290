// The pointer-jumping schedules (web/lib/schedules.js): each must cover its longest chain, or
// a long run would come out cut; the last pass leaps (scan.last also flags the starts).
import assert from 'node:assert/strict';
import { test } from 'node:test';
import {
  jumpSchedule, LEAP_JUMPS, MERGE_JUMPS, mergeSchedule, SCAN_DOUBLINGS, scanSchedule,
} from '../../web/lib/schedules.js';

const span = (schedule) => schedule.reduce((covered, jumps) => covered * (jumps + 1), 1);

test('a schedule covers its length, with as few passes as its steps allow', () => {
  for (const length of [1, 2, 3, 4, 9, 10, 26, 27, 28, 81, 82, 4097, 65537, 2 ** 24]) {
    for (const doublings of [0, 1, SCAN_DOUBLINGS]) {
      const schedule = jumpSchedule(length, doublings);
      assert.ok(schedule.length >= 1);
      assert.ok(span(schedule) >= length, `${length}/${doublings}: ${schedule}`);
      assert.equal(schedule.at(-1), LEAP_JUMPS);
      // One pass fewer would not cover it (before the last pass was made a leap).
      const shorter = schedule.slice(0, -1);
      if (shorter.length) assert.ok(span(shorter) < length, `${length}: ${schedule}`);
    }
  }
});

test('the scan doubles first, then leaps', () => {
  assert.deepEqual(scanSchedule(640, 480), [2, 2, 2, 8, 8]);
  assert.deepEqual(scanSchedule(1, 1), [LEAP_JUMPS]); // W + H = 2: one pass, which leaps
  const big = scanSchedule(4096, 4096);
  assert.deepEqual(big.slice(0, SCAN_DOUBLINGS), [2, 2, 2]);
  assert.ok(big.slice(SCAN_DOUBLINGS).every((j) => j === LEAP_JUMPS));
  assert.ok(span(big) >= 8192);
});

test('the merge makes passes of MERGE_JUMPS jumps', () => {
  assert.deepEqual(mergeSchedule(1), [MERGE_JUMPS]);
  assert.deepEqual(mergeSchedule(65), [MERGE_JUMPS]);
  assert.deepEqual(mergeSchedule(66), [MERGE_JUMPS, MERGE_JUMPS]);
  assert.deepEqual(mergeSchedule(4097), [64, 64]); // merge.step, merge.out
});
