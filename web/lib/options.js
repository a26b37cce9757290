// The detector's and the primitive stage's options, read from their one source of truth,
// options.schema.json (name, default, type, limits, unit, help, uniform and its transform).
// harness/options.py reads the same file: the two validators give the same messages, and
// uniformValue here and uniform_value there evaluate the same transforms (both are tested
// against the schema's examples).

import SCHEMA from './options.schema.json' with { type: 'json' };

export { SCHEMA as OPTION_SCHEMA };

/** The frozen defaults of one group of the schema ('detector' or 'primitives'). */
export function defaultsOf(group) {
  return Object.freeze(Object.fromEntries(
    Object.entries(SCHEMA[group].options).map(([key, spec]) => [key, spec.default])));
}

/** [low, high, integer] of each option of a group. */
export function limitsOf(group) {
  return Object.freeze(Object.fromEntries(Object.entries(SCHEMA[group].options)
    .map(([key, spec]) => [key, Object.freeze([spec.min, spec.max, spec.type === 'integer'])])));
}

/** A value as a message shows it: NaN and ±Infinity by name, strings quoted. */
export function describe(value) {
  if (typeof value === 'number') return String(value);
  if (value === undefined) return 'undefined';
  if (typeof value === 'bigint') return `${value}n`;
  if (typeof value === 'function' || typeof value === 'symbol') return typeof value;
  return JSON.stringify(value);
}

/**
 * A copy of `base` with `options` merged over it. Keys must be those of `defaults`; each value
 * a finite number within `limits[key]` = [low, high, integer]. `label` names the kind of
 * option in the messages ("option", "primitive option"). Unknown keys, non-numbers, NaN,
 * ±Infinity, non-integers and values out of range throw an error that names the option.
 */
export function validateAgainst(options, base, defaults, limits, label) {
  if (options === null || typeof options !== 'object' || Array.isArray(options)) {
    throw new TypeError(`${label}s must be an object, got ${options === null ? 'null' :
      Array.isArray(options) ? 'an array' : typeof options}`);
  }
  const merged = { ...base };
  for (const [key, value] of Object.entries(options)) {
    if (!Object.hasOwn(defaults, key)) {
      throw new RangeError(`unknown ${label} "${key}" (known: ${Object.keys(defaults).join(', ')})`);
    }
    const [low, high, integer] = limits[key];
    if (typeof value !== 'number') {
      throw new TypeError(`${label} "${key}" must be a number, got ${describe(value)}`);
    }
    if (!Number.isFinite(value)) {
      throw new RangeError(`${label} "${key}" must be a finite number, got ${describe(value)}`);
    }
    if (integer && !Number.isInteger(value)) {
      throw new RangeError(`${label} "${key}" must be an integer, got ${value}`);
    }
    if (value < low || value > high) {
      throw new RangeError(`${label} "${key}" must be in [${low}, ${high}], got ${value}`);
    }
    merged[key] = value;
  }
  return merged;
}

const TABLES = Object.fromEntries(Object.keys(SCHEMA).filter((g) => SCHEMA[g].options)
  .map((group) => [group, { defaults: defaultsOf(group), limits: limitsOf(group) }]));

/**
 * validateAgainst for one group of the schema ('detector', 'primitives'), which also checks
 * the group's `ordered` pairs (e.g. minAngle ≤ maxAngle) on the merged result.
 */
export function validateGroup(group, options, base = TABLES[group].defaults) {
  const { what, ordered = [] } = SCHEMA[group];
  const { defaults, limits } = TABLES[group];
  const merged = validateAgainst(options, base, defaults, limits, what);
  for (const [low, high] of ordered) {
    if (merged[low] > merged[high]) {
      throw new RangeError(`${what} "${low}" (${merged[low]}) must not exceed "${high}" (${merged[high]})`);
    }
  }
  return merged;
}

/**
 * The value of option `key`'s shader uniform for `value`: round((scale·x + offset)^power)
 * with the schema's transform (harness/options.py's uniform_value is the same formula).
 */
export function uniformValue(group, key, value) {
  const uniform = SCHEMA[group].options[key].uniform;
  const { scale = 1, offset = 0, power = 1, round = 'none' } = uniform.transform || {};
  const x = (scale * value + offset) ** power;
  return round === 'ceil' ? Math.ceil(x) : x;
}
