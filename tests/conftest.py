"""Shared fixtures: one headless Chromium per test session (browser tests), test images."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from harness import Harness, load_image

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data"
PHOTOS = DATA / "photos"
SHARED = ROOT.parent / "shared" / "data"


@pytest.fixture(scope="session")
def harness() -> Iterator[Harness]:
    """One browser for the whole session: launching one per test would dominate the run time."""
    with Harness() as h:
        yield h


def run_cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """``python -m harness ARGS`` from the repository root, output captured, never raising."""
    return subprocess.run(
        [sys.executable, "-m", "harness", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=240,
        env={**os.environ, **(env or {})},
        check=False,
    )


def photo(name: str) -> np.ndarray:
    return load_image(PHOTOS / name)


def photo_names() -> list[str]:
    return sorted(p.name for p in PHOTOS.iterdir() if p.suffix in {".png", ".jpg"})


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--update-goldens",
        action="store_true",
        default=False,
        help="rewrite tests/golden/*.json from the current pipeline instead of comparing",
    )


@pytest.fixture(scope="session")
def update_goldens(request: pytest.FixtureRequest) -> bool:
    """True under `pytest --update-goldens`: golden tests rewrite their files and skip."""
    return bool(request.config.getoption("--update-goldens"))
