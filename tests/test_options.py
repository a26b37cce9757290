"""The option schema (web/lib/options.schema.json) and what comes from it: both validators, the
uniform transforms, the CLI flags and the README's tables."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path

import pytest

from harness import options as schema
from harness import primitives, reference
from harness.cli import build_parser

ROOT = Path(__file__).resolve().parent.parent

# (group, options) pairs every validator must refuse, each with the message both give.
BAD = [
    ("detector", {"bogus": 1}),
    ("detector", {"gap": 9}),
    ("detector", {"minLength": 2.5}),
    ("detector", {"threshold": "30"}),
    ("detector", {"threshold": None}),
    ("detector", {"threshold": math.nan}),
    ("detector", {"threshold": math.inf}),
    ("detector", {"mergeGap": -math.inf}),
    ("detector", {"maxSegments": 0}),
    ("detector", {"minScore": 1e10}),
    ("primitives", {"window": 9}),
    ("primitives", {"minAngle": 120}),
    ("primitives", {"minDistance": 50}),
    ("primitives", {"maxDistance": math.nan}),
]


def python_message(group: str, options: dict) -> str:
    with pytest.raises(ValueError, match="option") as error:
        schema.validate_group(group, options)
    return str(error.value)


def test_every_option_is_complete_and_its_default_valid() -> None:
    for group in schema.GROUPS:
        for key, spec in schema.specs(group).items():
            assert spec["type"] in ("integer", "number"), key
            assert spec["min"] <= spec["default"] <= spec["max"], key
            assert spec["help"], key
            assert spec["label"], key
            assert "unit" in spec, key
            assert key.isidentifier(), key
        assert schema.validate_group(group, {}) == schema.defaults_of(group)


def test_callers_see_the_schema_defaults() -> None:
    assert reference.DEFAULT_OPTIONS == schema.DEFAULT_OPTIONS
    assert primitives.PRIMITIVE_DEFAULTS == schema.PRIMITIVE_DEFAULTS
    assert schema.DEFAULT_OPTIONS["threshold"] == 30.0
    assert isinstance(schema.DEFAULT_OPTIONS["angleBins"], int)
    assert isinstance(schema.DEFAULT_OPTIONS["threshold"], float)


def test_messages_name_the_option_and_the_value() -> None:
    assert python_message("detector", {"threshold": math.nan}) == (
        'option "threshold" must be a finite number, got NaN'
    )
    assert python_message("detector", {"mergeGap": -math.inf}) == (
        'option "mergeGap" must be a finite number, got -Infinity'
    )
    assert python_message("detector", {"gap": 9}) == 'option "gap" must be in [0, 3], got 9'
    assert python_message("primitives", {"minAngle": 120}) == (
        'primitive option "minAngle" (120) must not exceed "maxAngle" (110)'
    )
    assert "known: angleBins, threshold" in python_message("detector", {"bogus": 1})


def test_uniform_transforms_match_the_schema_examples() -> None:
    for group in schema.GROUPS:
        for key, spec in schema.specs(group).items():
            for value, expected in spec.get("uniform", {}).get("examples", []):
                assert schema.uniform_value(group, key, value) == expected, (key, value)
    # The twin's atom test uses the same value (the GPU's u_threshold2).
    assert schema.uniform_value("detector", "threshold", 30.0) == math.ceil((16 * 30.0) ** 2)


@pytest.mark.skipif(shutil.which("node") is None, reason="needs node")
def test_the_js_side_reads_the_same_schema_and_says_the_same() -> None:
    """options.js, run by node: the same defaults, the same messages for every bad input,
    and the same uniform values for the schema's examples."""
    cases = [[g, {k: _js(v) for k, v in o.items()}] for g, o in BAD]
    script = f"""
    import {{ OPTION_SCHEMA, defaultsOf, uniformValue, validateGroup }} from './web/lib/options.js';
    const revive = (v) => (v && v.js !== undefined ? Number(v.js) : v);
    const messages = {json.dumps(cases)}.map(([group, options]) => {{
      const given = Object.fromEntries(Object.entries(options).map(([k, v]) => [k, revive(v)]));
      try {{ validateGroup(group, given, defaultsOf(group)); return null; }}
      catch (error) {{ return error.message; }}
    }});
    const uniforms = [];
    for (const group of ['detector', 'primitives']) {{
      for (const [key, spec] of Object.entries(OPTION_SCHEMA[group].options)) {{
        for (const [value] of (spec.uniform && spec.uniform.examples) || []) {{
          uniforms.push([group, key, value, uniformValue(group, key, value)]);
        }}
      }}
    }}
    console.log(JSON.stringify({{ messages, uniforms,
      defaults: [defaultsOf('detector'), defaultsOf('primitives')] }}));
    """
    out = subprocess.run(
        ["node", "--no-warnings", "--input-type=module", "-e", script],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    )
    got = json.loads(out.stdout)
    for (group, options), message in zip(BAD, got["messages"], strict=True):
        expected = python_message(group, options)
        value = next(iter(options.values()))
        if value is None or isinstance(value, str):  # each language shows its own literal
            expected = expected.replace(repr(value), json.dumps(value))
        assert message == expected, (group, options)
    for group, key, value, uniform in got["uniforms"]:
        assert uniform == schema.uniform_value(group, key, value), (key, value)
    assert got["defaults"] == [schema.DEFAULT_OPTIONS, schema.PRIMITIVE_DEFAULTS]


def _js(value: object) -> object:
    """JSON has no NaN or Infinity: they travel as {"js": "NaN"} and are revived in node."""
    if isinstance(value, float) and not math.isfinite(value):
        return {"js": schema.as_js(value)}
    return value


def test_cli_has_one_flag_per_option_with_the_schema_help() -> None:
    parser = build_parser()
    detect = parser._subparsers._group_actions[0].choices["detect"]  # type: ignore[union-attr]
    flags = {a.dest: a for a in detect._actions}
    for group, prefix in (("detector", ""), ("primitives", "prim_")):
        for key, spec in schema.specs(group).items():
            action = flags[prefix + key]
            assert action.option_strings == [schema.flag_name(key)]
            assert spec["help"] in action.help
            assert action.default is None  # only given options travel; defaults merge once
    assert schema.flag_name("minParallelLength") == "--min-parallel-length"


def test_readme_tables_agree_with_the_schema() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert schema.readme_with_tables(text) == text, (
        "README.md's option tables differ from web/lib/options.schema.json: "
        "run python scripts/options_tables.py"
    )
    for group in schema.GROUPS:
        for key in schema.specs(group):
            assert f"| `{key}` |" in text
