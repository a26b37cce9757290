// One validator for the option objects of the detector (linemaps.js) and of the primitive
// stage (primitives.js): every bad input gets an error that names it (harness/reference.py's
// validate_against is its Python twin).

/**
 * A copy of `base` with `options` merged over it. Keys must be those of `defaults`; each value
 * a finite number within `limits[key]` = [low, high, integer]. `label` names the kind of
 * option in the messages ("option", "primitive option").
 */
export function validateAgainst(options, base, defaults, limits, label) {
  if (options === null || typeof options !== 'object') {
    throw new TypeError(`${label}s must be an object, got ${options === null ? 'null' : typeof options}`);
  }
  const merged = { ...base };
  for (const [key, value] of Object.entries(options)) {
    if (!(key in defaults)) {
      throw new RangeError(`unknown ${label} "${key}" (known: ${Object.keys(defaults).join(', ')})`);
    }
    const [low, high, integer] = limits[key];
    if (typeof value !== 'number') {
      throw new TypeError(`${label} "${key}" must be a number, got ${JSON.stringify(value)}`);
    }
    if (!Number.isFinite(value)) { // JSON.stringify would print NaN and Infinity as null
      throw new RangeError(`${label} "${key}" must be a finite number, got ${value}`);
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
