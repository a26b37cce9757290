"""The detector's and the primitive stage's options, from their one source of truth.

``web/lib/options.schema.json`` holds each option's name, default, type, limits, unit, help
text and shader uniform; ``web/lib/options.js`` reads the same file. This module is its Python
side: the defaults and limits (``DEFAULT_OPTIONS``, ``PRIMITIVE_DEFAULTS``), the validator, whose
messages are word for word those of the JS one, the CLI's flag names, and ``uniform_value``, the
twin of options.js's ``uniformValue`` (both are tested against the schema's examples).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

SCHEMA_PATH = Path(__file__).resolve().parent.parent / "web" / "lib" / "options.schema.json"


def _load_schema() -> dict[str, Any]:
    # An installed package carries a copy of the schema next to this module (pyproject.toml);
    # a checkout reads web/lib's own.
    for path in (SCHEMA_PATH, Path(__file__).resolve().parent / "options.schema.json"):
        if path.is_file():
            with open(path, encoding="utf-8") as f:
                return json.load(f)
    raise FileNotFoundError(f"options schema not found at {SCHEMA_PATH}")


SCHEMA: dict[str, Any] = _load_schema()
GROUPS = ("detector", "primitives", "markers")


def specs(group: str) -> dict[str, dict[str, Any]]:
    """The schema's entries of one group, by option name, in the schema's order."""
    return SCHEMA[group]["options"]


def kind_of(spec: dict[str, Any]) -> type:
    """int for an integer option, float for a number."""
    return int if spec["type"] == "integer" else float


def defaults_of(group: str) -> dict[str, Any]:
    """The defaults of one group, each as its kind (ints stay ints, numbers are floats)."""
    return {key: kind_of(spec)(spec["default"]) for key, spec in specs(group).items()}


def limits_of(group: str) -> dict[str, tuple[float, float, type]]:
    """``(low, high, kind)`` per option of one group."""
    return {
        key: (kind_of(spec)(spec["min"]), kind_of(spec)(spec["max"]), kind_of(spec))
        for key, spec in specs(group).items()
    }


DEFAULT_OPTIONS: dict[str, Any] = defaults_of("detector")
OPTION_LIMITS: dict[str, tuple[float, float, type]] = limits_of("detector")
PRIMITIVE_DEFAULTS: dict[str, Any] = defaults_of("primitives")
PRIMITIVE_LIMITS: dict[str, tuple[float, float, type]] = limits_of("primitives")


def as_js(x: Any) -> str:
    """A number as JavaScript's ``String(x)`` prints it, so both sides' messages agree."""
    if isinstance(x, bool) or not isinstance(x, int | float):
        return repr(x)
    if isinstance(x, float):
        if math.isnan(x):
            return "NaN"
        if math.isinf(x):
            return "Infinity" if x > 0 else "-Infinity"
        if x.is_integer() and abs(x) < 1e21:
            return str(int(x))
    return repr(x)


def validate_against(
    options: dict[str, Any] | None,
    defaults: dict[str, Any],
    limits: dict[str, tuple[float, float, type]],
    what: str,
) -> dict[str, Any]:
    """``options`` merged over ``defaults``, each checked against its ``(low, high, kind)`` in
    ``limits``; errors name the key (``what`` says which kind of option it is): unknown keys,
    non-numbers, NaN and ±Infinity, non-integers and values out of range. Values come back as
    their kind (int or float). options.js's validateAgainst is the same, message for message."""
    if options is not None and not isinstance(options, dict):
        raise ValueError(f"{what}s must be an object, got {type(options).__name__}")
    merged = dict(defaults)
    for key, value in (options or {}).items():
        if key not in limits:
            raise ValueError(f'unknown {what} "{key}" (known: {", ".join(limits)})')
        low, high, kind = limits[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f'{what} "{key}" must be a number, got {value!r}')
        if not math.isfinite(value):
            raise ValueError(f'{what} "{key}" must be a finite number, got {as_js(value)}')
        if kind is int and int(value) != value:
            raise ValueError(f'{what} "{key}" must be an integer, got {as_js(value)}')
        if not low <= value <= high:
            span = f"[{as_js(low)}, {as_js(high)}]"
            raise ValueError(f'{what} "{key}" must be in {span}, got {as_js(value)}')
        merged[key] = kind(value)
    return merged


def validate_group(
    group: str, options: dict[str, Any] | None, base: dict[str, Any] | None = None
) -> dict[str, Any]:
    """validate_against for one group of the schema, over ``base`` (the group's defaults),
    which also checks the group's ``ordered`` pairs (minAngle ≤ maxAngle, …)."""
    what = SCHEMA[group]["what"]
    merged = validate_against(
        options, defaults_of(group) if base is None else base, limits_of(group), what
    )
    for low, high in SCHEMA[group].get("ordered", []):
        if merged[low] > merged[high]:
            raise ValueError(
                f'{what} "{low}" ({as_js(merged[low])}) must not exceed '
                f'"{high}" ({as_js(merged[high])})'
            )
    return merged


def validate_options(options: dict[str, Any] | None = None) -> dict[str, Any]:
    """Detector options merged over the defaults; bad ones raise ValueError naming them."""
    return validate_group("detector", options)


def validate_primitive_options(options: dict[str, Any] | None = None) -> dict[str, Any]:
    """Primitive options merged over the defaults; bad ones raise ValueError naming them."""
    return validate_group("primitives", options)


def uniform_value(group: str, key: str, value: float) -> int | float:
    """The value of option ``key``'s shader uniform: round((scale·x + offset)^power) with the
    schema's transform, in float64 as JavaScript computes it (options.js's uniformValue); an
    int for an integer uniform."""
    uniform = specs(group)[key]["uniform"]
    transform = uniform.get("transform", {})
    scale, offset = float(transform.get("scale", 1)), float(transform.get("offset", 0))
    x = (scale * value + offset) ** int(transform.get("power", 1))
    if transform.get("round") == "ceil":
        x = math.ceil(x)
    return int(x) if uniform.get("int") else x


def flag_name(option: str) -> str:
    """The CLI flag of an option: ``minLength`` → ``--min-length``."""
    return "--" + "".join("-" + c.lower() if c.isupper() else c for c in option)


def help_text(group: str, key: str) -> str:
    """The option's one help text, as the CLI, the README and the demo show it."""
    return specs(group)[key]["help"]


def markdown_table(group: str, indent: str = "") -> str:
    """The README's table of one group: option, default, range (with unit), help."""
    rows = ["| option | default | range | meaning |", "|---|---|---|---|"]
    for key, spec in specs(group).items():
        unit = f" {spec['unit']}" if spec["unit"] else ""
        step = "integer " if spec["type"] == "integer" else ""
        span = f"{step}{as_js(spec['min'])} … {as_js(spec['max'])}{unit}"
        rows.append(f"| `{key}` | {as_js(spec['default'])} | {span} | {spec['help']} |")
    return "\n".join(indent + row for row in rows) + "\n"


def readme_with_tables(text: str) -> str:
    """``text`` (the README) with each ``<!-- options:GROUP -->`` … ``<!-- /options:GROUP -->``
    block replaced by that group's table, indented as its opening marker is."""
    for group in GROUPS:
        begin, end = f"<!-- options:{group} -->", f"<!-- /options:{group} -->"
        head, sep, rest = text.partition(begin)
        if not sep or end not in rest:
            raise ValueError(f"README has no {begin} … {end} block")
        indent = head[head.rfind("\n") + 1 :]
        _, _, tail = rest.partition(end)
        text = f"{head}{begin}\n{markdown_table(group, indent)}{indent}{end}{tail}"
    return text
