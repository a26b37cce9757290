#!/usr/bin/env python3
"""Scores the NumPy twin (harness.reference, the GPU's output bit for bit) on the *tuning* sets
with given options, so that accuracy changes can be tried without a browser.

    .venv/bin/python scripts/tune-twin.py [--options JSON] [--count N] [--york N] [--sets LIST]
                                          [--peers] [--held-out]

Prints, per set, F@10 with every ground truth, F@10 and sAP10 with ground truth under 10 px
ignored (the issue's convention), sAP10 with every GT, precision and recall. ``--peers`` adds
OpenCV's LSD, pytlsd and EDLines on the same images (cached, they do not change).

Held-out discipline (docs/ACCURACY.md): the broadened sets come from the tuning seed
(``synthetic.TUNING_SEED``); ``--held-out`` switches them to ``HELD_OUT_SEED`` and is for the
one report at the end of a change, never for choosing between variants.

The scenes are cached as .npz under ``--cache`` (default /tmp/lsm-tune-cache): generating a
broadened scene costs more than detecting in it.
"""

from __future__ import annotations

import argparse
import json
import pickle
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from harness import baselines, bench, reference, synthetic  # noqa: E402

SETS = ("synth-low", "synth-high", "broad-low", "broad-high", "york")


def dataset(name: str, count: int, york: int, held_out: bool, cache: Path) -> bench.Dataset | None:
    seed = synthetic.HELD_OUT_SEED if held_out else synthetic.TUNING_SEED
    key = cache / f"{name}-{count if name != 'york' else york}-s{seed}.pickle"
    if key.exists():
        return pickle.loads(key.read_bytes())
    if name.startswith("synth-"):
        level = name.split("-")[1]
        items = synthetic.benchmark_set(level, count)
        ds = bench.Dataset(name=name, items=items, seeds="tuning")
    elif name.startswith("broad-"):
        level = name.split("-")[1]
        scenes = synthetic.broad_set(level, count, seed=seed)
        ds = bench.Dataset(
            name=f"{name}-s{seed}",
            items=[(n, sc.image, sc.gt) for n, sc in scenes],
            masks=[sc.ignore for _, sc in scenes],
            labels=[sc.labels for _, sc in scenes],
        )
    else:
        ds = bench.load_yorkurban(bench.YORKURBAN, limit=york)
        if ds is None:
            print(f"YorkUrban not found at {bench.YORKURBAN}: skipped", file=sys.stderr)
            return None
    store(key, ds)
    return ds


def store(key: Path, value: object) -> None:
    """Writes a cache entry atomically: several tuning runs may share the cache."""
    key.parent.mkdir(parents=True, exist_ok=True)
    tmp = key.with_suffix(f".{time.monotonic_ns()}.tmp")
    tmp.write_bytes(pickle.dumps(value))
    tmp.replace(key)


def twin(options: dict) -> bench.DetectFn:
    score = reference.FIELDS.index("score")

    def detect(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        seg = reference.detect(image, options)
        return seg[:, :4].astype(np.float64), seg[:, score].astype(np.float64)

    return detect


def row(label: str, r: bench.AccuracyResult) -> str:
    p = r.prf[10.0]
    s = r.prf_short_ignored or {"f": float("nan")}
    return (
        f"{label:<28} F {p['f']:.3f}  F≥10 {s['f']:.3f}  sAP {100 * r.sap[10.0]:5.1f}  "
        f"sAP≥10 {100 * r.sap_short_ignored:5.1f}  P {p['precision']:.3f}  R {p['recall']:.3f}  "
        f"det {r.n_det}"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--options", default="{}", help="detector options as JSON (over defaults)")
    ap.add_argument("--count", type=int, default=10, help="scenes per synthetic set (10)")
    ap.add_argument("--york", type=int, default=15, help="YorkUrban dev photos (15; 51 = all)")
    ap.add_argument("--sets", default=",".join(SETS), help=f"comma-separated of {SETS}")
    ap.add_argument("--peers", action="store_true", help="also LSD, pytlsd, EDLines (cached)")
    ap.add_argument("--held-out", action="store_true", help="held-out seed: the final report only")
    ap.add_argument("--cache", type=Path, default=Path("/tmp/lsm-tune-cache"))
    args = ap.parse_args()
    try:
        options = json.loads(args.options)
    except json.JSONDecodeError as error:
        ap.error(f"--options is not JSON: {error}")
    names = [s.strip() for s in args.sets.split(",") if s.strip()]
    for name in names:
        if name not in SETS:
            ap.error(f"--sets: unknown set {name!r}; choose from {', '.join(SETS)}")
    print(f"options {json.dumps(options)}" + ("  (HELD-OUT seed)" if args.held_out else ""))
    for name in names:
        ds = dataset(name, args.count, args.york, args.held_out, args.cache)
        if ds is None:
            continue
        t0 = time.perf_counter()
        r = bench.evaluate(ds, "ours", twin(options))
        print(row(f"{ds.name} ({len(ds.items)})", r) + f"  [{time.perf_counter() - t0:.0f} s]")
        if args.peers:
            for peer in ("opencv_lsd", "pytlsd", "opencv_edlines"):
                if peer not in baselines.DETECTORS:
                    continue
                key = args.cache / f"peer-{peer}-{ds.name}-{len(ds.items)}.pickle"
                if key.exists():
                    pr = pickle.loads(key.read_bytes())
                else:
                    pr = bench.evaluate(ds, peer, bench.baseline_detector(peer))
                    pr.details = []
                    store(key, pr)
                print(row(f"  {peer}", pr))
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
