"""``python -m harness bench-paired``: base and head timed in one run, their outputs compared."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from harness import bench_paired
from harness.synthetic import make_scene

from .conftest import ROOT, run_cli

pytestmark = pytest.mark.skipif(
    subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True).returncode
    != 0,
    reason="bench-paired exports --base with git; this is no git checkout",
)


def test_exported_web_is_the_committed_tree() -> None:
    with bench_paired.exported_web("HEAD") as web:
        committed = subprocess.run(
            ["git", "-C", str(ROOT), "show", "HEAD:web/lib/linemaps.js"],
            capture_output=True,
            check=True,
        ).stdout
        assert (web / "lib" / "linemaps.js").read_bytes() == committed
        assert (web / "harness.html").is_file()
    assert not web.exists()  # removed afterwards


def test_unknown_base_is_one_line_naming_it() -> None:
    result = run_cli("bench-paired", "--base", "no-such-rev-xyz")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "no-such-rev-xyz" in lines[0]


def test_pairs_tell_a_changed_output_from_the_same(tmp_path: Path) -> None:
    """Head = base gives 'same output'; a head whose default minLength differs does not."""
    scene, _ = make_scene(np.random.default_rng(3), 160, 120)
    images = [("scene", scene)]
    changed = tmp_path / "web"
    with bench_paired.exported_web("HEAD") as base:
        shutil.copytree(base, changed)
        schema = changed / "lib" / "options.schema.json"
        data = json.loads(schema.read_text())
        data["detector"]["options"]["minLength"]["default"] = 40
        schema.write_text(json.dumps(data))
        settings = bench_paired.PairSettings(rounds=2, frames=1, warmup=0, options={})
        quiet = lambda _text: None  # noqa: E731
        same, notes = bench_paired.run_pairs(["chromium"], base, base, images, settings, quiet)
        differ, _ = bench_paired.run_pairs(["chromium"], base, changed, images, settings, quiet)
    assert notes == []
    assert [r.same_output for r in same] == [True]
    assert same[0].base_segments == same[0].head_segments > 0
    assert [r.same_output for r in differ] == [False]
    assert differ[0].head_segments < differ[0].base_segments
    assert min(same[0].base_ms, same[0].head_ms, differ[0].head_ms) > 0
    assert "| chromium | scene |" in bench_paired.table(differ, "HEAD")


def test_a_base_page_from_before_the_frame_fields_pairs_as_the_same(tmp_path: Path) -> None:
    """A base commit's page that does not report `kernel` and `threshold` (older than them)
    still pairs, and the same line list is 'same output'."""
    scene, _ = make_scene(np.random.default_rng(3), 160, 120)
    older = tmp_path / "web"
    with bench_paired.exported_web("HEAD") as head:
        shutil.copytree(head, older)
        page = older / "harness.js"
        text = page.read_text()
        stripped = text.replace("kernel: result.kernel,", "").replace(
            "threshold: result.threshold,", ""
        )
        assert stripped.count("result.kernel") == 0 < text.count("result.kernel")
        page.write_text(stripped)
        settings = bench_paired.PairSettings(rounds=1, frames=1, warmup=0, options={})
        rows, notes = bench_paired.run_pairs(
            ["chromium"], older, head, [("scene", scene)], settings, lambda _text: None
        )
    assert notes == []
    assert [r.same_output for r in rows] == [True]
