"""What `pip install .` puts into site-packages: only the harness package, with its schema."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_install_lands_only_the_harness_package(tmp_path: Path) -> None:
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target),
         str(ROOT)],
        check=True, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    top = {p.name for p in target.iterdir() if not p.name.endswith(".dist-info")}
    assert top == {"harness", "bin"}  # no top-level `server`, `tests` or `web`
    assert not (target / "harness" / "golden.py").exists()  # the golden matcher is the tests'
    assert (target / "harness" / "server.py").is_file()
    schema = target / "harness" / "options.schema.json"
    assert schema.is_file()
    assert not schema.is_symlink()
    assert schema.read_bytes() == (ROOT / "web" / "lib" / "options.schema.json").read_bytes()
    assert (target / "harness" / "reference" / "line_list.py").is_file()
    tables = target / "harness" / "dictionaries"  # the marker dictionaries, as files
    assert tables.is_dir()
    assert not tables.is_symlink()
    assert (tables / "NOTICE").is_file()
    assert sorted(p.name for p in tables.glob("*.json")) == sorted(
        p.name for p in (ROOT / "web" / "lib" / "dictionaries").glob("*.json")
    )
    # The installed copy, imported from outside the repository, reads its own schema.
    probe = (
        f"import sys; sys.path[:0] = [{str(target)!r}];"
        "import harness.options as o, harness.reference as r;"
        "print(o.DEFAULT_OPTIONS['threshold'], r.__file__)"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe],
        cwd=tmp_path, check=True, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    threshold, where = out.stdout.split()
    assert threshold == "30.0"
    assert where.startswith(str(target))
