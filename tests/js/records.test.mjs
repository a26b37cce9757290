// The records detect() returns (web/lib/records.js): the three planes interleaved, merged-away
// pieces (length 0) dropped, in list order.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import { interleave, longestOf, SEGMENT_FIELDS } from '../../web/lib/records.js';

const stride = SEGMENT_FIELDS.length;

/** Planes of `entries` (each 12 numbers: the record's fields in order). */
function planes(entries) {
  return [0, 1, 2].map((p) => Float32Array.from(entries.flatMap((e) => e.slice(p * 4, p * 4 + 4))));
}

const record = (i, length) => SEGMENT_FIELDS.map((field, k) =>
  (field === 'length' ? length : i * 100 + k));

test('the fields are the three planes in order, twelve of them', () => {
  assert.equal(stride, 12);
  assert.deepEqual(SEGMENT_FIELDS.slice(0, 5), ['x1', 'y1', 'x2', 'y2', 'length']);
  assert.ok(Object.isFrozen(SEGMENT_FIELDS));
});

test('interleave keeps every field of the kept entries and drops zero lengths', () => {
  const entries = [record(0, 5), record(1, 0), record(2, 7.5), record(3, -1), record(4, 1)];
  const out = interleave(planes(entries), entries.length);
  assert.equal(out.length, 3 * stride);
  assert.deepEqual(Array.from(out), [...record(0, 5), ...record(2, 7.5), ...record(4, 1)]);
});

test('interleave reads only the first `count` entries', () => {
  const entries = [record(0, 3), record(1, 4), record(2, 5)];
  const out = interleave(planes(entries), 2);
  assert.deepEqual(Array.from(out), [...record(0, 3), ...record(1, 4)]);
  assert.equal(interleave(planes([]), 0).length, 0);
});

test('longestOf is the largest length field, 0 for none', () => {
  const entries = [record(0, 3), record(1, 40.25), record(2, 5)];
  assert.equal(longestOf(interleave(planes(entries), 3)), 40.25);
  assert.equal(longestOf(new Float32Array(0)), 0);
});
