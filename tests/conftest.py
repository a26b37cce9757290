"""Shared fixtures: one browser per engine and test session (browser tests), test images.

The engine matrix: a test marked ``engines`` runs once in every engine of ``--engines`` (or
$LINEMAPS_ENGINES; default all four: chromium on SwiftShader, chromium on llvmpipe, firefox,
webkit); every other browser test runs in Chromium on SwiftShader only. Each engine's browser is
started once, for all the tests that use it, and closed before the next engine's starts.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from harness import Harness, load_image
from harness.engines import MATRIX, matrix_names

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data"
PHOTOS = DATA / "photos"


# Engine name -> (browser, renderer): the renderer is checked against the one that renders.
ENGINES = MATRIX


def selected_engines(config: pytest.Config) -> list[str]:
    text = config.getoption("--engines") or os.environ.get("LINEMAPS_ENGINES") or "all"
    try:
        return matrix_names(text)
    except ValueError as error:
        raise pytest.UsageError(f"--engines: {error}") from None


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    if "engine" not in metafunc.fixturenames:
        return
    if metafunc.definition.get_closest_marker("engines"):
        names = selected_engines(metafunc.config)
    else:
        names = ["chromium"]
    metafunc.parametrize("engine", names, indirect=True, scope="session")


@pytest.fixture(scope="session")
def engine(request: pytest.FixtureRequest) -> str:
    """The engine a browser test runs in (a name of ENGINES)."""
    return str(request.param)


FLOAT_DIFFERENCES = pytest.StashKey[dict[str, dict[str, float]]]()


@pytest.fixture(scope="session")
def float_differences(pytestconfig: pytest.Config) -> dict[str, dict[str, float]]:
    """engine -> field -> the largest |GPU − NumPy| the parity tests saw (printed at the end)."""
    return pytestconfig.stash.setdefault(FLOAT_DIFFERENCES, {})


def pytest_terminal_summary(terminalreporter: Any, config: pytest.Config) -> None:
    seen = config.stash.get(FLOAT_DIFFERENCES, {})
    if not seen:
        return
    terminalreporter.section("largest float difference from the NumPy twin, per engine")
    for name, fields in seen.items():
        text = ", ".join(f"{f} {v:.2e}" for f, v in fields.items() if v) or "none: identical"
        terminalreporter.write_line(f"{name}: {text}")


@pytest.fixture(scope="session")
def harness(engine: str) -> Iterator[Harness]:
    """One browser per engine for the whole session: one per test would dominate the run time."""
    browser, renderer = ENGINES[engine]
    with Harness(browser=browser, renderer=renderer) as h:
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


def end_errors(segments: np.ndarray, sides: np.ndarray) -> np.ndarray:
    """(N, M): for each segment and side, the larger of the two endpoint distances, under the
    better pairing of ends (segments have no direction). A segment lies on a side when it is
    small; ``harness.scoring.endpoint_distance`` is the benchmark's summed form instead."""
    ends = np.asarray(segments, float)[:, :4].reshape(-1, 1, 2, 2)
    truth = np.asarray(sides, float)[:, :4].reshape(1, -1, 2, 2)
    same = np.hypot(*(ends - truth).transpose(3, 0, 1, 2)).max(axis=-1)
    swapped = np.hypot(*(ends - truth[:, :, ::-1]).transpose(3, 0, 1, 2)).max(axis=-1)
    return np.minimum(same, swapped)


def clean_rectangle(square: bool = False) -> np.ndarray:
    """The clean-frame tests' scene, 160×120: an 80×60 rectangle 10 grey levels above a ground
    of 100 (with ``square``, also a 14 px square 10 above it), blurred by σ 0.7 as a lens
    would, no noise: a clean frame (noise σ ≲ 1.2)."""
    from harness import synthetic

    image = np.full((120, 160), 100.0)
    image[30:90, 40:120] += 10
    if square:
        image[50:64, 130:144] += 10
    return np.clip(np.rint(synthetic.gaussian_blur(image, 0.7)), 0, 255).astype(np.uint8)


def dark_phone_frame(size: tuple[int, int] = (120, 160), seed: int = 1) -> np.ndarray:
    """A flat dark frame (grey 60) through the broadened high-noise camera (Bayer noise,
    demosaicked, JPEG at q35–60): the 2×2 blocks alone would call it clean; the 4×4 blocks'
    sums do not."""
    from harness import synthetic

    rng = np.random.default_rng(seed)
    return synthetic._camera(np.full(size, 60.0), synthetic.CAMERAS["high"], rng)


def with_noise(image: np.ndarray, sigma: float = 2.0, seed: int = 2) -> np.ndarray:
    """``image`` with Gaussian noise of ``sigma`` grey levels (σ 2: a quiet frame, not clean)."""
    rng = np.random.default_rng(seed)
    return np.clip(np.rint(image + rng.normal(0, sigma, image.shape)), 0, 255).astype(np.uint8)


def reports_per_side(seg: np.ndarray, sides: np.ndarray, tol: float = 1.5) -> np.ndarray:
    """How many segments have both ends within ``tol`` px of each side's ends."""
    return (end_errors(seg, sides) < tol).sum(axis=0)


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--update-goldens",
        action="store_true",
        default=False,
        help="rewrite tests/golden/*.json from the current pipeline instead of comparing",
    )
    parser.addoption(
        "--engines",
        default=None,
        help="comma-separated engines for the tests marked 'engines' "
        f"({', '.join(ENGINES)}, or all; default $LINEMAPS_ENGINES or all)",
    )


@pytest.fixture(scope="session")
def update_goldens(request: pytest.FixtureRequest) -> bool:
    """True under `pytest --update-goldens`: golden tests rewrite their files and skip."""
    return bool(request.config.getoption("--update-goldens"))
