"""The benchmark's aggregation and report writer, without a browser (fake detectors)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest

from harness import bench, synthetic
from harness.cli import build_parser


def _scene(polygon: list[tuple[float, float]], gray: float) -> tuple[np.ndarray, np.ndarray]:
    """A 96×96 anti-aliased render of one convex polygon and its sides as ground truth."""
    poly = np.asarray(polygon, np.float64)
    image = synthetic.render_polygons(96, 96, 120.0, [(poly, gray)])
    return image, np.hstack([poly, np.roll(poly, -1, axis=0)])


@pytest.fixture(scope="module")
def tiny_set() -> bench.Dataset:
    """Two tiny synthetic images (a square, a triangle): sides far apart from each other."""
    square = _scene([(20.0, 20.0), (70.0, 20.0), (70.0, 70.0), (20.0, 70.0)], 200.0)
    triangle = _scene([(15.0, 80.0), (48.0, 12.0), (82.0, 78.0)], 30.0)
    items = [("square", *square), ("triangle", *triangle)]
    return bench.Dataset(name="tiny", items=items, description="2 scenes 96×96")


def _lookup(dataset: bench.Dataset) -> dict[bytes, np.ndarray]:
    return {image.tobytes(): gt for _, image, gt in dataset.items}


def test_perfect_detector_scores_one(tiny_set: bench.Dataset) -> None:
    gts = _lookup(tiny_set)
    result = bench.evaluate(tiny_set, "perfect", lambda image: (gts[image.tobytes()], None))
    n_gt = sum(len(gt) for _, _, gt in tiny_set.items)
    assert (result.images, result.n_gt, result.n_det) == (2, n_gt, n_gt)
    for t in bench.THRESHOLDS:
        assert result.sap[t] == pytest.approx(1.0)
        prf = result.prf[t]
        assert (prf["precision"], prf["recall"], prf["f"]) == (1.0, 1.0, 1.0)
    assert result.recall[-1] == pytest.approx(1.0)


def test_shifted_detector_matches_at_10_not_5(tiny_set: bench.Dataset) -> None:
    """Both endpoints moved by (3, 3): endpoint distance sqrt(4 * 9) = 6 px."""
    gts = _lookup(tiny_set)

    def shifted(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        gt = gts[image.tobytes()]
        return gt + 3.0, np.arange(len(gt), 0, -1, dtype=np.float64)

    result = bench.evaluate(tiny_set, "shifted", shifted)
    assert result.prf[5.0]["tp"] == 0
    assert result.prf[5.0]["f"] == 0.0
    assert result.sap[5.0] == 0.0
    assert result.prf[10.0]["f"] == 1.0
    assert result.sap[10.0] == pytest.approx(1.0)


def test_half_the_segments_plus_junk(tiny_set: bench.Dataset) -> None:
    """Micro-averaged over the set: counts are summed before P/R/F."""
    gts = _lookup(tiny_set)
    junk = np.array([[0.0, 0.0, 1.0, 90.0]])

    def half(image: np.ndarray) -> tuple[np.ndarray, None]:
        gt = gts[image.tobytes()]
        return np.vstack([gt[: len(gt) // 2], junk]), None

    result = bench.evaluate(tiny_set, "half", half)
    kept = sum(len(gt) // 2 for _, _, gt in tiny_set.items)
    prf = result.prf[10.0]
    assert (prf["tp"], prf["n_det"], prf["n_gt"]) == (kept, kept + 2, result.n_gt)
    assert prf["precision"] == pytest.approx(kept / (kept + 2))
    assert prf["recall"] == pytest.approx(kept / result.n_gt)


def test_duplicates_are_counted(tiny_set: bench.Dataset) -> None:
    """Every edge reported twice: half the detections are double reports."""
    gts = _lookup(tiny_set)
    result = bench.evaluate(
        tiny_set, "twice", lambda image: (np.vstack([gts[image.tobytes()]] * 2) + 0.5, None)
    )
    assert result.n_det == 2 * result.n_gt
    assert result.duplicates == result.n_gt
    assert result.prf[10.0]["precision"] == pytest.approx(0.5)


def test_gray_of_uses_the_gpu_luma() -> None:
    rgba = np.zeros((2, 3, 4), np.uint8)
    rgba[..., 0] = 255
    assert bench.gray_of(rgba).tolist() == [[77, 77, 77], [77, 77, 77]]
    gray = np.full((2, 2), 9, np.uint8)
    assert bench.gray_of(gray) is gray


def _report(tiny_set: bench.Dataset) -> bench.Report:
    gts = _lookup(tiny_set)
    accuracy = bench.evaluate(tiny_set, "fake", lambda image: (gts[image.tobytes()], None))
    speed = [
        bench.SpeedResult(bench.OURS, 640, 480, 4.0, 5.0, 30, 100),
        bench.SpeedResult(bench.OURS_ASYNC, 640, 480, float("nan"), 6.0, 30, 100),
        bench.SpeedResult("LSD (native)", 640, 480, 20.0, 20.5, 30, 200),
    ]
    profile = bench.ProfileResult(640, 480, {"gradient.x": 1.5, "atoms": 2.5}, 4.5, 30)
    return bench.Report(
        meta={"CPU": "test CPU, 2 logical CPUs", "Renderer": "`fake`"},
        accuracy=[accuracy],
        datasets=[tiny_set],
        speed=speed,
        profiles=[profile],
        notes=["a note"],
        plots={"PR curves": "img/pr-tiny.png"},
        command=".venv/bin/python -m harness bench",
    )


def _table_after(text: str, header_start: str) -> list[list[str]]:
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(header_start))
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip("|").split("|")])
    return rows


def test_report_has_the_expected_tables(tiny_set: bench.Dataset, tmp_path: Path) -> None:
    path = tmp_path / "docs" / "BENCHMARKS.md"
    bench.write_report(_report(tiny_set), path)
    text = path.read_text()
    assert text.startswith("# Benchmarks")
    for heading in ("## Machine", "## Accuracy", "## Speed", "## Reproduce"):
        assert heading in text
    assert "test CPU, 2 logical CPUs" in text
    assert "![PR curves](img/pr-tiny.png)" in text

    accuracy = _table_after(text, "| Set |")
    assert accuracy[0] == list(bench.ACCURACY_HEADERS)
    for column in ("sAP10", "P@5", "R@5", "F@5", "P@10", "R@10", "F@10"):
        assert column in accuracy[0]
    assert accuracy[1][0] == ":---"
    assert accuracy[2][:2] == ["tiny", "fake"]
    assert accuracy[2][accuracy[0].index("sAP10")] == "100.0"
    assert accuracy[2][accuracy[0].index("F@10")] == "1.000"
    assert accuracy[2][accuracy[0].index("Dup@10")] == "0.000"

    speed = _table_after(text, "| Method |")
    assert speed[0] == list(bench.SPEED_HEADERS)
    assert [row[0] for row in speed[2:]] == [bench.OURS, bench.OURS_ASYNC, "LSD (native)"]
    assert speed[2][2:4] == ["4.00", "5.00"]
    assert speed[3][2:4] == ["–", "6.00"]  # detectAsync: no pipeline figure

    ratios = _table_after(text, "| Comparator |")
    assert [row[0] for row in ratios[2:]] == ["LSD (native)"]  # against detect(), not ours
    assert ratios[2][-2:] == ["4.10×", "5.00×"]  # 20.5 / 5 total, 20 / 4 pipeline

    passes = _table_after(text, "| Pass |")
    assert passes[0] == ["Pass", "640×480 ms"]
    assert ["**sum of passes**", "4.00"] in passes
    assert "4 ms summed vs 4 ms unprofiled (1.00×)" in text


def test_cli_has_the_bench_flags() -> None:
    args = build_parser().parse_args(
        ["bench", "--quick", "--no-speed", "--images", "2", "--frames", "4", "--out", "x.md"]
    )
    assert isinstance(args, argparse.Namespace)
    assert args.command == "bench"
    assert (args.quick, args.no_speed, args.no_accuracy) == (True, True, False)
    assert (args.images, args.frames, args.out) == (2, 4, Path("x.md"))


def test_both_conventions_and_breakdowns(tiny_set: bench.Dataset) -> None:
    """A detector that finds only the long sides: the short-GT convention drops the short
    ones from the counts, and the length bins show where recall was lost."""
    gts = _lookup(tiny_set)
    extra_short = np.array([[90.0, 5.0, 90.0, 12.0]])  # 7 px, in no shape: a short GT

    def with_short(items: list) -> list:
        return [(n, img, np.vstack([gt, extra_short])) for n, img, gt in items]

    dataset = bench.Dataset("tiny+short", with_short(tiny_set.items), seeds="held-out")
    result = bench.evaluate(dataset, "fake", lambda image: (gts[image.tobytes()], None))
    n_long = sum(len(gt) for _, _, gt in tiny_set.items)
    assert result.prf[10.0]["n_gt"] == n_long + 2
    assert result.prf[10.0]["recall"] == pytest.approx(n_long / (n_long + 2))
    assert result.prf_short_ignored is not None
    assert result.prf_short_ignored["n_gt"] == n_long
    assert result.prf_short_ignored["f"] == 1.0
    assert result.sap_short_ignored == pytest.approx(1.0)

    by_length = bench.binned_recall(result, "length", bench.LENGTH_BINS)
    assert by_length["0–10"] == (0, 2)
    assert sum(n for _, n in by_length.values()) == n_long + 2
    assert all(hit == n for b, (hit, n) in by_length.items() if b != "0–10")
    by_contrast = bench.binned_recall(result, "contrast", bench.CONTRAST_BINS)
    assert by_contrast["0–10"] == (0, 2)  # the short GT lies on flat background
    assert bench.binned_precision(result) == {
        b: (n, n) for b, (_, n) in by_length.items() if b != "0–10"
    }

    rows = _table_after(bench.convention_table([result]), "| Set |")
    assert rows[0] == list(bench.CONVENTION_HEADERS)
    assert rows[2][:3] == ["tiny+short", "held-out", "fake"]
    assert rows[2][bench.CONVENTION_HEADERS.index("F@10 (GT ≥10)")] == "1.000"
    assert rows[2][bench.CONVENTION_HEADERS.index("sAP10 (GT ≥10)")] == "100.0"


def test_no_speed_run_replaces_only_the_accuracy_block(
    tiny_set: bench.Dataset, tmp_path: Path
) -> None:
    full = bench.render_report(_report(tiny_set))
    old_speed = full[full.index("## Speed") :]
    gts = _lookup(tiny_set)
    half = bench.evaluate(tiny_set, "half", lambda image: (gts[image.tobytes()][:2], None))
    accuracy_only = bench.Report(
        meta={"Date": "today"}, accuracy=[half], datasets=[tiny_set], accuracy_notes=["run x"]
    )
    spliced = bench.splice_accuracy(full, bench.render_report(accuracy_only))
    assert spliced[spliced.index("## Speed") :] == old_speed
    assert spliced.startswith(full[: full.index(bench.ACCURACY_BEGIN)])
    assert "| tiny | half |" in spliced
    assert "| tiny | fake |" not in spliced
    assert "- run x" in spliced
    # A report from before the markers: the old "## Accuracy" section is replaced.
    legacy = full.replace(bench.ACCURACY_BEGIN + "\n", "").replace(bench.ACCURACY_END + "\n", "")
    spliced = bench.splice_accuracy(legacy, bench.render_report(accuracy_only))
    assert spliced.count("## Accuracy\n") == 1
    assert "| tiny | half |" in spliced
    assert spliced[spliced.index("## Speed") :] == old_speed


def test_broad_sets_report_tuning_and_held_out_apart() -> None:
    sets = bench.broad_sets(1)
    assert [(d.name, d.seeds) for d in sets] == [
        (f"broad-low-s{synthetic.TUNING_SEED}", "tuning"),
        (f"broad-low-s{synthetic.HELD_OUT_SEED}", "held-out"),
        (f"broad-high-s{synthetic.TUNING_SEED}", "tuning"),
        (f"broad-high-s{synthetic.HELD_OUT_SEED}", "held-out"),
    ]
    low = sets[0]
    assert low.masks is not None
    assert low.labels is not None
    gts = _lookup(low)
    result = bench.evaluate(low, "perfect", lambda image: (gts[image.tobytes()], None))
    assert result.prf[10.0]["f"] == 1.0
    by_element = bench.binned_recall(result, "element")
    assert set(by_element) == set(low.labels[0].tolist())
    assert all(hit == n for hit, n in by_element.values())
    assert set(bench.median_endpoint_error(result).values()) == {0.0}
    table = _table_after(bench.breakdown_table([result], "element"), "| Set |")
    assert table[0][:2] == ["Set", "Detector"]
    assert "err thin bars" in table[0]


def test_the_report_keeps_sections_other_benchmarks_wrote(tmp_path: Path) -> None:
    out = tmp_path / "BENCHMARKS.md"
    section = "<!-- section:bench-dask -->\n## On Dask\nfigures\n<!-- /section:bench-dask -->"
    out.write_text(f"# Benchmarks\nold figures\n\n{section}\n")
    bench.write_report(bench.Report(), out)
    text = out.read_text()
    assert "old figures" not in text
    assert text.count(section) == 1


def test_yorkurban_is_found_from_a_nested_worktree(tmp_path: Path) -> None:
    # ../shared beside the main checkout; a worktree one folder deeper still finds it.
    york = tmp_path / "shared" / "data" / "yorkurban-dev"
    york.mkdir(parents=True)
    assert bench._shared_yorkurban(tmp_path / "main") == york
    assert bench._shared_yorkurban(tmp_path / "wt" / "branch") == york
    # None anywhere above: the path beside the checkout, which the benchmark reports missing.
    elsewhere = tmp_path / "other" / "checkout"
    york.rmdir()
    assert (
        bench._shared_yorkurban(elsewhere)
        == tmp_path / "other" / "shared" / "data" / "yorkurban-dev"
    )
