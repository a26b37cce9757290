#!/usr/bin/env python3
"""Writes the README's option tables from web/lib/options.schema.json.

    python scripts/options_tables.py          rewrite README.md's tables in place
    python scripts/options_tables.py --check  exit 1 if README.md disagrees with the schema

tests/test_options.py runs the check, so a schema change without this script fails the tests.
"""

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from harness.options import readme_with_tables  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check, write nothing")
    args = parser.parse_args()
    readme = ROOT / "README.md"
    text = readme.read_text(encoding="utf-8")
    wanted = readme_with_tables(text)
    if args.check:
        if wanted != text:
            print(
                "README.md's option tables differ from web/lib/options.schema.json; run "
                "python scripts/options_tables.py",
                file=sys.stderr,
            )
            return 1
        return 0
    readme.write_text(wanted, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
