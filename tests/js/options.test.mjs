// Option validation (web/lib/options.js and its users): every bad input gets an error that
// names it, and a good one is merged over the base without touching it.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import {
  DEFAULT_OPTIONS, OPTION_LIMITS, PRIMITIVE_DEFAULTS, validateOptions, validatePrimitiveOptions,
} from '../../web/lib/linemaps.js';
import { OPTION_SCHEMA, uniformValue, validateAgainst } from '../../web/lib/options.js';
import { validateKinds } from '../../web/lib/primitives.js';

const DEFAULTS = Object.freeze({ size: 4, ratio: 0.5 });
const LIMITS = { size: [1, 8, true], ratio: [0, 1, false] };
const check = (options, base = DEFAULTS) =>
  validateAgainst(options, base, DEFAULTS, LIMITS, 'thing');

test('a valid object is merged over the base, which is left alone', () => {
  const base = { size: 2, ratio: 0.25 };
  assert.deepEqual(check({ ratio: 1 }, base), { size: 2, ratio: 1 });
  assert.deepEqual(base, { size: 2, ratio: 0.25 });
  assert.deepEqual(check({}), DEFAULTS);
});

test('each bad input is named in its error', () => {
  assert.throws(() => check(null), { name: 'TypeError', message: /things must be an object, got null/ });
  assert.throws(() => check(3), { name: 'TypeError', message: /got number/ });
  assert.throws(() => check({ colour: 1 }), { name: 'RangeError', message: /unknown thing "colour" \(known: size, ratio\)/ });
  assert.throws(() => check({ size: '4' }), { name: 'TypeError', message: /thing "size" must be a number, got "4"/ });
  assert.throws(() => check({ size: NaN }), { name: 'RangeError', message: /thing "size" must be a finite number, got NaN/ });
  assert.throws(() => check({ ratio: -Infinity }), { name: 'RangeError', message: /got -Infinity/ });
  assert.throws(() => check({ size: 2.5 }), { name: 'RangeError', message: /"size" must be an integer, got 2.5/ });
  assert.throws(() => check({ ratio: 1.5 }), { name: 'RangeError', message: /"ratio" must be in \[0, 1\], got 1.5/ });
  assert.throws(() => check({ size: 0 }), { name: 'RangeError', message: /"size" must be in \[1, 8\]/ });
});

test('the detector options: defaults within their limits, every key limited', () => {
  assert.deepEqual(Object.keys(OPTION_LIMITS).sort(), Object.keys(DEFAULT_OPTIONS).sort());
  for (const [key, value] of Object.entries(DEFAULT_OPTIONS)) {
    const [low, high, integer] = OPTION_LIMITS[key];
    assert.ok(value >= low && value <= high, key);
    if (integer) assert.ok(Number.isInteger(value), key);
  }
  assert.deepEqual(validateOptions(), DEFAULT_OPTIONS);
  assert.equal(validateOptions({ gap: 3 }).gap, 3);
  assert.throws(() => validateOptions({ angleBins: 7 }), /"angleBins"/);
  assert.throws(() => validateOptions({ minLenght: 7 }), /unknown option "minLenght"/);
});

test('the primitive options: their pairs of bounds are ordered, kinds are known', () => {
  assert.deepEqual(validatePrimitiveOptions(), PRIMITIVE_DEFAULTS);
  assert.throws(() => validatePrimitiveOptions({ minAngle: 120, maxAngle: 100 }), /"minAngle"/);
  assert.throws(() => validatePrimitiveOptions({ minDistance: 50, maxDistance: 40 }),
    /"minDistance"/);
  assert.deepEqual(validateKinds(['parallel', 'quads']), ['quads', 'parallel']);
  assert.throws(() => validateKinds(['circles']), /unknown primitive "circles"/);
  assert.throws(() => validateKinds('quads'), { name: 'TypeError' });
});

test('each uniform transform gives the schema\'s examples (harness/options.py is held to the same)', () => {
  for (const group of ['detector', 'primitives']) {
    for (const [key, spec] of Object.entries(OPTION_SCHEMA[group].options)) {
      for (const [value, expected] of (spec.uniform && spec.uniform.examples) || []) {
        assert.equal(uniformValue(group, key, value), expected, `${key}(${value})`);
      }
    }
  }
});
