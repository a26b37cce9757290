"""The command line: one JSON document, several images per run, bad inputs named, overlays."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from harness import Harness, HarnessError
from harness import reference as ref

from .conftest import PHOTOS, run_cli

pytestmark = pytest.mark.browser


def test_detect_prints_one_json_document_for_several_images(tmp_path: Path) -> None:
    broken = tmp_path / "broken.png"
    broken.write_text("this is not a PNG")
    missing = tmp_path / "missing.jpg"
    good = [str(PHOTOS / "building.jpg"), str(PHOTOS / "box.png")]
    overlay = tmp_path / "overlay"
    proc = run_cli("detect", good[0], str(broken), str(missing), good[1], "--overlay", str(overlay))

    assert proc.returncode == 1, proc.stderr
    document = json.loads(proc.stdout)  # stdout is pure JSON, nothing else
    assert document["renderer"], "the renderer string must name the WebGL implementation"
    assert document["browser"]["name"] == "chromium"
    assert int(document["browser"]["version"].split(".")[0]) >= 100
    assert isinstance(document["options"], dict)
    results = document["results"]
    assert [r["image"] for r in results] == [good[0], str(broken), str(missing), good[1]]
    sizes = {r["image"]: (r["width"], r["height"]) for r in results if "error" not in r}
    assert sizes == {good[0]: (868, 600), good[1]: (324, 223)}
    for result in results:
        if "error" in result:
            continue
        assert result["ms"] > 0
        assert isinstance(result["segments"], list)
        for segment in result["segments"]:
            assert {"x1", "y1", "x2", "y2"} <= segment.keys()
    # Each bad input is named on stderr, and the good ones were still processed.
    assert "broken.png: not an image" in proc.stderr
    assert "missing.jpg: no such file" in proc.stderr
    # Overlays: one PNG per good image, the image's size.
    written = sorted(p.name for p in overlay.iterdir())
    assert written == ["box.png", "building.png"]
    with Image.open(overlay / "building.png") as im:
        assert im.size == (868, 600)


def test_folder_input_and_jsonl_stream(tmp_path: Path) -> None:
    folder = tmp_path / "images"
    folder.mkdir()
    for name in ("home.jpg", "left01.jpg"):
        (folder / name).write_bytes((PHOTOS / name).read_bytes())
    (folder / "notes.txt").write_text("not an image, and not picked up by folder expansion")
    proc = run_cli("detect", "--jsonl", str(folder))
    assert proc.returncode == 0, proc.stderr
    lines = [json.loads(line) for line in proc.stdout.splitlines()]
    assert "header" in lines[0]
    assert lines[0]["header"]["renderer"]
    assert [Path(r["image"]).name for r in lines[1:]] == ["home.jpg", "left01.jpg"]


def test_missing_chromium_exits_2_with_install_hint(tmp_path: Path) -> None:
    proc = run_cli(
        "detect", str(PHOTOS / "box.png"), env={"LINEMAPS_CHROMIUM": str(tmp_path / "nope")}
    )
    assert proc.returncode == 2
    assert "apt-get install chromium" in proc.stderr
    assert proc.stdout == ""


def test_detector_flags_and_the_reference_backend_agree() -> None:
    image = str(PHOTOS / "box.png")
    gpu = run_cli("detect", image, "--min-length", "20", "--gap", "1")
    cpu = run_cli("detect", image, "--min-length", "20", "--gap", "1", "--backend", "reference")
    assert gpu.returncode == 0, gpu.stderr
    assert cpu.returncode == 0, cpu.stderr
    g, c = json.loads(gpu.stdout), json.loads(cpu.stdout)
    assert c["renderer"] == "numpy-reference"
    assert g["options"]["minLength"] == 20
    assert g["options"]["gap"] == 1
    assert g["options"] == c["options"]
    gs, cs = g["results"][0]["segments"], c["results"][0]["segments"]
    assert len(gs) == len(cs) > 10
    # What the frame took: box.png's edges are sharp, so `blur` 3 takes the 5x5 on both.
    for key, value in (("kernel", 5), ("threshold", 30)):
        assert g["results"][0][key] == c["results"][0][key] == value, key
    for a, b in zip(gs, cs, strict=True):
        assert a["bin"] == b["bin"]
        assert a["atoms"] == b["atoms"]
        assert abs(a["x1"] - b["x1"]) < 0.01
        assert abs(a["y2"] - b["y2"]) < 0.01
        # -log10 NFA, the a-contrario value a caller can threshold: every reported segment
        # passed the test (logEpsilon -1), so it is at least 1, the same on both backends.
        assert a["nfa"] >= 1.0
        assert abs(a["nfa"] - b["nfa"]) < 0.01
    assert all(s["length"] >= 19 for s in gs)


def test_bad_option_value_is_named_and_nothing_runs() -> None:
    proc = run_cli("detect", str(PHOTOS / "box.png"), "--gap", "9")
    assert proc.returncode == 2
    assert 'option "gap" must be in [0, 3], got 9' in proc.stderr
    assert proc.stdout == ""


def test_the_reference_names_a_bad_option_as_the_browser_does(harness: Harness) -> None:
    # Both backends validate the same table; their messages are the same words and numbers.
    for options in ({"minScore": -1}, {"threshold": 0.5}, {"gap": 9}):
        with pytest.raises(ValueError, match=next(iter(options))) as cpu:
            ref.detect(np.zeros((8, 8), np.uint8), options)
        with pytest.raises(HarnessError) as gpu:
            harness.detect(np.zeros((8, 8), np.uint8), options)
        assert str(cpu.value) in str(gpu.value), (str(cpu.value), str(gpu.value))
