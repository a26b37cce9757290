// The records detect() returns (web/lib/records.js): the three planes interleaved, merged-away
// pieces (length 0) dropped, in list order.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import { interleave, longestOf, SEGMENT_FIELDS } from '../../web/lib/records.js';

const stride = SEGMENT_FIELDS.length;

const at = (name) => SEGMENT_FIELDS.indexOf(name);

/** Planes of `entries` (records of SEGMENT_FIELDS), as nfa.frag writes them: the third
 * plane's second channel holds nfa, not polarity. */
function planes(entries) {
  return [0, 1, 2].map((p) => Float32Array.from(entries.flatMap((e) => {
    const texel = e.slice(p * 4, p * 4 + 4);
    if (p === 2) texel[1] = e[at('nfa')];
    return texel;
  })));
}

/** A record whose fields are distinct numbers; polarity follows its angle (i·100 + 5). */
const record = (i, length) => SEGMENT_FIELDS.map((field, k) => {
  if (field === 'length') return length;
  if (field === 'polarity') return i * 100 + at('angle') < 180 ? 1 : -1;
  return i * 100 + k;
});

test('the fields are the three planes in order, then nfa from the polarity channel', () => {
  assert.equal(stride, 13);
  assert.deepEqual(SEGMENT_FIELDS.slice(0, 5), ['x1', 'y1', 'x2', 'y2', 'length']);
  assert.deepEqual(SEGMENT_FIELDS.slice(7), ['score', 'contrast', 'polarity', 'atoms', 'rms', 'nfa']);
  assert.ok(Object.isFrozen(SEGMENT_FIELDS));
});

test('interleave derives polarity from the angle and takes nfa from its channel', () => {
  const out = interleave(planes([record(0, 5), record(2, 5)]), 2);
  assert.equal(out[at('polarity')], 1); // angle 5°
  assert.equal(out[stride + at('polarity')], -1); // angle 205°
  assert.equal(out[at('nfa')], at('nfa'));
  assert.equal(out[stride + at('nfa')], 200 + at('nfa'));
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
