"""What `pip install .` puts into site-packages: only the harness package, with its schema."""

from __future__ import annotations

import hashlib
import shutil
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


def _dev_sh_ensure_python(venv_stamp: str, extras: str, tmp_path: Path) -> str:
    """Runs dev.sh's own ``ensure_python`` in a scratch directory whose ``.venv`` holds only a
    stamp and a fake interpreter, with pip replaced by an echo: returns what it would do."""
    root = ROOT
    (tmp_path / ".venv" / "bin").mkdir(parents=True)
    fake = tmp_path / ".venv" / "bin" / "python"
    fake.write_text('#!/bin/sh\necho "pip $*"\n')
    fake.chmod(0o755)
    shutil.copy(root / "pyproject.toml", tmp_path / "pyproject.toml")
    (tmp_path / ".venv" / ".installed").write_text(venv_stamp + "\n")
    script = (root / "scripts" / "dev.sh").read_text()
    # Only the function definitions: everything before the job dispatch.
    functions = script.split('job="${1:-}"')[0].replace("set -euo pipefail", "")
    functions = functions.replace('cd "$(dirname "$0")/.."', "")
    out = subprocess.run(
        ["bash", "-c", functions + f'\nensure_python "{extras}"\ncat .venv/.installed'],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
    )
    return out.stdout + out.stderr


def test_dev_sh_serve_keeps_a_venv_with_more_extras(tmp_path: Path) -> None:
    """``dev.sh serve`` after ``dev.sh test`` must not reinstall (nor ``test`` again after)."""
    digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes())
    stamp = f"{digest.hexdigest()[:16]}-test,bench,dask"
    out = _dev_sh_ensure_python(stamp, "test", tmp_path)
    assert "setting up" not in out, out
    assert "pip" not in out, out
    assert out.strip() == stamp  # the fuller stamp stays


def test_dev_sh_installs_a_missing_extra_or_a_changed_pyproject(tmp_path: Path) -> None:
    digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes())
    stamp = f"{digest.hexdigest()[:16]}-test"
    out = _dev_sh_ensure_python(stamp, "test,bench,dask", tmp_path / "a")
    assert "setting up .venv" in out, out
    assert "-e .[test,bench,dask]" in out, out
    out = _dev_sh_ensure_python("0000000000000000-test,bench,dask", "test", tmp_path / "b")
    assert "setting up .venv" in out, out
    assert "-e .[test]" in out, out
