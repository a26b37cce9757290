"""Golden line lists: the WebGL pipeline against tests/golden/*.json, and the matcher itself.

Rewrite the goldens on purpose with ``pytest tests/test_golden.py --update-goldens``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from harness import Detection, Harness
from harness.browser import BrowserInfo
from harness.reference import FIELDS, validate_options

from .golden import (
    OTHER_RENDERER,
    SAME_RENDERER,
    UPDATE_HINT,
    compare_golden,
    format_diff,
    image_sha256,
    match_segments,
    read_golden,
    write_golden,
)
from .golden_cases import CASES, GOLDEN_DIR, PHOTO_FILES, SYNTHETIC, case_image, golden_path

ROOT = Path(__file__).resolve().parent.parent

# --------------------------------------------------------------------------- the goldens


@pytest.mark.browser
@pytest.mark.engines
@pytest.mark.parametrize("case", CASES)
def test_golden(case: str, harness: Harness, update_goldens: bool) -> None:
    image = case_image(case)
    # The full options, passed explicitly: what is recorded is exactly what ran.
    options = validate_options({})
    detection = harness.detect(image, options)
    path = golden_path(case)
    shown = path.relative_to(ROOT)
    if update_goldens:
        before = ""
        if path.exists():
            try:
                old = read_golden(path)
                diff = SAME_RENDERER.match(old.segments[:, :4], detection.segments[:, :4])
                before = f"; vs the old file: {diff.summary()}"
            except ValueError as error:
                before = f"; the old file was unreadable: {error}"
        write_golden(path, case, options, harness.info, detection, image)
        pytest.skip(f"golden rewritten: {shown} ({len(detection)} segments{before})")
    if not path.exists():
        pytest.fail(
            f"no golden file {shown} for case {case!r}: create it with `{UPDATE_HINT}` "
            "(and commit it)",
            pytrace=False,
        )
    comparison = compare_golden(
        read_golden(path), detection, options=options, info=harness.info, image=image
    )
    assert comparison.ok, comparison.report()


def test_there_are_enough_golden_cases() -> None:
    assert len(CASES) >= 12
    assert len(PHOTO_FILES) >= 6
    assert len(SYNTHETIC) >= 6
    assert len(set(CASES)) == len(CASES)


def test_synthetic_cases_are_deterministic() -> None:
    for name, make in SYNTHETIC.items():
        first, second = make(), make()
        assert first.dtype == np.uint8, name
        assert image_sha256(first) == image_sha256(second), name


def test_every_golden_file_belongs_to_a_case() -> None:
    orphans = sorted(p.name for p in GOLDEN_DIR.glob("*.json") if p.stem not in CASES)
    assert not orphans, f"golden files without a case in tests/golden_cases.py: {orphans}"


# --------------------------------------------------------------------------- the matcher


def _segments() -> np.ndarray:
    """Five well separated segments with all of reference.FIELDS."""
    ends = np.array(
        [
            [10.0, 20.0, 110.0, 20.0],
            [30.0, 40.0, 30.0, 140.0],
            [50.0, 50.0, 90.0, 90.0],
            [200.0, 10.0, 150.0, 60.0],
            [120.0, 150.0, 220.0, 160.0],
        ]
    )
    rows = []
    for k, (x1, y1, x2, y2) in enumerate(ends):
        length = float(np.hypot(x2 - x1, y2 - y1))
        angle = float(np.degrees(np.arctan2(y2 - y1, x2 - x1)) % 360)
        values = {
            "length": length,
            "angle": angle,
            "bin": round(angle / 11.25) % 32,
            "score": length * 0.3,
            "contrast": 80.0 + k,
            "polarity": 1.0 if angle < 180 else -1.0,
            "atoms": round(length) - 3,
            "rms": 0.1,
            "nfa": length * 0.7,
        }
        rows.append([x1, y1, x2, y2, *(values[name] for name in FIELDS[4:])])
    return np.array(rows)


def test_identical_lists_match() -> None:
    seg = _segments()
    diff = match_segments(seg, seg.astype(np.float32), fields=FIELDS)
    assert diff.ok
    assert [(m.expected, m.actual) for m in diff.matched] == [(k, k) for k in range(len(seg))]
    assert diff.max_shift < 1e-5
    assert "5 matched (0 moved, 0 changed), 0 missing, 0 extra" in format_diff(diff)


def test_a_removed_segment_is_missing() -> None:
    seg = _segments()
    diff = match_segments(seg, np.delete(seg, 2, axis=0), fields=FIELDS)
    assert not diff.ok
    assert diff.missing == [2]
    assert diff.extra == []
    assert diff.moved == []
    assert "missing  #2 (50.0,50.0)-(90.0,90.0) len 56.6 bin 4" in format_diff(diff)


def test_an_added_segment_is_extra() -> None:
    seg = _segments()
    added = seg[0].copy()
    added[:4] = [300.0, 300.0, 300.0, 250.0]
    diff = match_segments(seg, np.vstack([seg, added]), fields=FIELDS)
    assert not diff.ok
    assert diff.extra == [5]
    assert diff.missing == []
    assert "extra    #5 (300.0,300.0)-(300.0,250.0) len 50.0" in format_diff(diff)


def test_a_shifted_segment_is_moved_by_the_shift() -> None:
    seg = _segments()
    shifted = seg.copy()
    shifted[3, [0, 2]] += 0.3
    diff = match_segments(seg, shifted, tolerance_px=0.05, fields=FIELDS)
    assert not diff.ok
    assert diff.missing == diff.extra == []
    assert [m.expected for m in diff.moved] == [3]
    assert diff.moved[0].shift == pytest.approx(0.3)
    assert diff.moved[0].angle_delta == pytest.approx(0.0, abs=1e-9)
    assert "moved    #3 by 0.3 px (tolerance 0.05)" in format_diff(diff)
    # Within a looser tolerance the same shift is fine.
    assert match_segments(seg, shifted, tolerance_px=0.5, fields=FIELDS).ok


def test_a_turned_segment_is_moved_by_its_angle() -> None:
    seg = _segments()[:1, :4]
    turned = seg.copy()
    turned[0, 3] += 2.0  # the far end 2 px down: 1.1° on 100 px
    diff = match_segments(seg, turned, tolerance_px=5.0, angle_tol_deg=0.5)
    assert [m.expected for m in diff.moved] == [0]
    assert diff.moved[0].angle_delta == pytest.approx(np.degrees(np.arctan2(2, 100)))


def test_a_reversed_segment_is_missing_and_extra() -> None:
    seg = _segments()
    reversed_ = seg.copy()
    reversed_[1, :4] = seg[1, [2, 3, 0, 1]]
    diff = match_segments(seg, reversed_)
    assert diff.missing == [1]
    assert diff.extra == [1]
    assert len(diff.matched) == 4


def test_matching_is_one_to_one_nearest_first() -> None:
    seg = _segments()[:1, :4]
    near = seg + np.array([0.1, 0.0, 0.1, 0.0])
    nearer = seg + np.array([0.01, 0.0, 0.01, 0.0])
    diff = match_segments(seg, np.vstack([near, nearer]), tolerance_px=0.05)
    assert [(m.expected, m.actual) for m in diff.matched] == [(0, 1)]
    assert diff.extra == [0]
    assert diff.ok is False


def test_candidates_beyond_the_match_radius_do_not_match() -> None:
    seg = _segments()[:1, :4]
    far = seg + np.array([4.0, 0.0, 4.0, 0.0])  # distance sqrt(32) = 5.66 > 5
    assert match_segments(seg, far).missing == [0]
    assert match_segments(seg, far, match_radius=6.0).moved[0].shift == pytest.approx(4.0)


def test_integer_fields_must_be_equal() -> None:
    seg = _segments()
    changed = seg.copy()
    changed[4, FIELDS.index("bin")] += 1
    changed[0, FIELDS.index("atoms")] -= 1
    diff = match_segments(seg, changed, fields=FIELDS)
    assert not diff.ok
    assert diff.moved == diff.missing == diff.extra == []
    assert sorted((c.match.expected, c.field) for c in diff.changed) == [(0, "atoms"), (4, "bin")]
    assert "changed  #4 -> #4 bin 1 != 2" in format_diff(diff)


def test_float_fields_have_tolerances_and_angles_wrap() -> None:
    seg = _segments()
    other = seg.copy()
    other[0, FIELDS.index("angle")] = 359.99  # 0° before: a 0.01° turn
    other[1, FIELDS.index("contrast")] += 1.0  # beyond 0.05 gray levels
    diff = match_segments(seg, other, fields=FIELDS, field_tolerances=SAME_RENDERER.fields)
    assert [(c.match.expected, c.field) for c in diff.changed] == [(1, "contrast")]
    loose = match_segments(seg, other, fields=FIELDS, field_tolerances=OTHER_RENDERER.fields)
    assert loose.ok


def test_empty_lists() -> None:
    seg = _segments()
    assert match_segments(np.zeros((0, 12)), np.zeros((0, 12)), fields=FIELDS).ok
    assert match_segments(seg, np.zeros((0, 12)), fields=FIELDS).missing == list(range(5))
    assert match_segments(np.zeros((0, 4)), seg[:, :4]).extra == list(range(5))


def test_format_diff_limits_each_section() -> None:
    seg = _segments()
    report = format_diff(match_segments(seg, np.zeros((0, 12))), limit=2)
    assert report.count("\nmissing  #") == 2
    assert "... and 3 more" in report
    # Longest first: segment 4 (100.5 px) before segment 0 (100 px).
    assert report.index("missing  #4") < report.index("missing  #0")


# --------------------------------------------------------------------------- golden files


def _info(renderer: str = "Test Renderer", chromium: str = "HeadlessChrome/1.0") -> BrowserInfo:
    return BrowserInfo(
        chromium=chromium,
        renderer="WebKit WebGL",
        unmasked_renderer=renderer,
        vendor="WebKit",
        version="WebGL 2.0 (OpenGL ES 3.0 Chromium)",
        max_texture_size=8192,
        user_agent="test",
    )


def _detection(segments: np.ndarray, width: int = 256, height: int = 192) -> Detection:
    return Detection(width, height, segments.astype(np.float32), list(FIELDS))


def test_golden_file_round_trip(tmp_path: Path) -> None:
    seg = _segments()
    seg[0, 0] = -1e-6  # rounds to zero: written as 0.0, not -0.0
    image = np.arange(256 * 192, dtype=np.uint32).reshape(192, 256).astype(np.uint8)
    options = validate_options({})
    path = write_golden(tmp_path / "case.json", "case", options, _info(), _detection(seg), image)
    text = path.read_text()
    data = json.loads(text)
    assert list(data) == [
        *("case", "options", "renderer", "chromium", "webgl", "image", "fields", "count"),
        "segments",
    ]
    assert data["renderer"] == "Test Renderer"
    assert data["image"] == {"width": 256, "height": 192, "sha256": image_sha256(image)}
    assert data["options"] == options
    assert "-0.0" not in text
    assert len(text.splitlines()) == 9 + 1 + len(seg) + 2  # header, "[", one per segment, "]}"
    bin_column = FIELDS.index("bin")
    assert all(isinstance(row[bin_column], int) for row in data["segments"])

    golden = read_golden(path)
    assert golden.case == "case"
    assert golden.count == len(seg)
    assert golden.fields == list(FIELDS)
    np.testing.assert_allclose(golden.segments, seg.astype(np.float32), atol=1e-4)
    # Writing the same detection again gives the same bytes.
    write_golden(tmp_path / "again.json", "case", options, _info(), _detection(seg), image)
    assert (tmp_path / "again.json").read_text() == text


def test_read_golden_rejects_malformed_files(tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    path.write_text("{not json")
    with pytest.raises(ValueError, match="cannot read golden file"):
        read_golden(path)
    path.write_text(json.dumps({"case": "x"}))
    with pytest.raises(ValueError, match="missing keys"):
        read_golden(path)


def test_compare_golden_strict_on_same_renderer_loose_on_another(tmp_path: Path) -> None:
    seg = _segments()
    image = np.zeros((192, 256), np.uint8)
    options = validate_options({})
    path = write_golden(tmp_path / "c.json", "c", options, _info(), _detection(seg), image)
    golden = read_golden(path)
    shifted = seg.copy()
    shifted[2, [0, 2]] += 0.2

    same = compare_golden(golden, _detection(shifted), options=options, info=_info(), image=image)
    assert not same.ok
    assert same.tolerances is SAME_RENDERER
    assert "moved    #2 by 0.2 px (tolerance 0.05)" in same.report()
    assert UPDATE_HINT in same.report()

    other = compare_golden(
        golden, _detection(shifted), options=options, info=_info("Other GPU"), image=image
    )
    assert other.ok, other.report()
    assert other.tolerances is OTHER_RENDERER
    assert "looser other renderer tolerance 0.5 px" in other.report()


def test_compare_golden_fails_on_changed_image_or_options(tmp_path: Path) -> None:
    seg = _segments()
    image = np.zeros((192, 256), np.uint8)
    options = validate_options({})
    path = write_golden(tmp_path / "c.json", "c", options, _info(), _detection(seg), image)
    golden = read_golden(path)
    changed_image = image.copy()
    changed_image[0, 0] = 1
    result = compare_golden(
        golden,
        _detection(seg),
        options=validate_options({"threshold": 20}),
        info=_info(),
        image=changed_image,
    )
    assert result.diff.ok
    assert not result.ok
    report = result.report()
    assert "input image changed" in report
    assert "threshold: 30.0 -> 20.0" in report
