#!/usr/bin/env python3
"""Pairs the marker stage of an older ``web/`` against this tree's, in one page, alternating.

Usage: ``.venv/bin/python scripts/pair-markers.py [--old REF] [--new REF] [--browser
chromium|firefox|webkit] [--renderer swiftshader|llvmpipe] [--frames N] [--rounds R]
[--dictionary NAME]``.

Both ``web/`` trees (``git archive REF web``; the new one the working tree's unless ``--new``
names a commit) are served side by side
and one page loads both detectors (one WebGL2 context each). On each of bench-markers' synthetic
640×480 frames (seed 0: every condition and marker-free clutter), each round times
``detect(frame)`` (lines only), ``detect(frame, {primitives: ['quads']})`` with the marker
search's quad options, and ``detect(frame, {primitives: ['markers']})`` (with a camera), for
old and new, the order of the six variants reversed every other round. Prints median ms per
variant, the decode's own cost (markers − quads) and the marker request's (markers − lines),
old and new, and the load average. The markers each side reports (ids, corners, hamming,
quads, pose) are hashed per frame: the run fails unless every frame's hash is equal.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from harness.bench_markers import scenes  # noqa: E402
from harness.bench_paired import exported_web  # noqa: E402
from harness.browser import Harness, to_rgba  # noqa: E402

PAGE_HTML = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>pair markers</title></head>
<body><canvas id="a" width="1" height="1"></canvas><canvas id="b" width="1" height="1"></canvas>
<script type="module" src="pair.js"></script></body></html>
"""

PAGE_SCRIPT = r"""
import { createLineDetector as createOld } from './old/lib/linemaps.js';
import { createLineDetector as createNew } from './new/lib/linemaps.js';

const page = { state: 'loading', error: null };
window.harnessPage = page;

function plain(m) {
  const out = { count: m.count, ids: Array.from(m.ids), corners: Array.from(m.corners),
    hamming: Array.from(m.hamming), quads: Array.from(m.quads) };
  if (m.rotation) {
    out.rotation = Array.from(m.rotation);
    out.translation = Array.from(m.translation);
    out.reprojection = Array.from(m.reprojection);
  }
  return out;
}

async function start() {
  const sides = { old: await createOld(document.getElementById('a')),
    new: await createNew(document.getElementById('b')) };
  page.info = () => sides.new.info();
  page.run = async (key, width, height, markerOptions, quadOptions, rounds) => {
    const response = await fetch(`/_harness/blob/${encodeURIComponent(key)}`);
    const frame = { data: new Uint8Array(await response.arrayBuffer()), width, height };
    const outputs = {};
    for (const [name, d] of Object.entries(sides)) {
      outputs[name] = plain(d.detect(frame, { primitives: ['markers'], markerOptions }).markers);
    }
    const variants = [];
    for (const [name, d] of Object.entries(sides)) {
      variants.push([`${name}.lines`, () => d.detect(frame)]);
      variants.push([`${name}.quads`, () => d.detect(frame, { primitives: ['quads'],
        primitiveOptions: quadOptions })]);
      variants.push([`${name}.markers`, () => d.detect(frame, { primitives: ['markers'],
        markerOptions })]);
    }
    const times = Object.fromEntries(variants.map(([k]) => [k, []]));
    for (let r = 0; r < rounds; r++) {
      const order = r % 2 ? [...variants].reverse() : variants;
      for (const [name, run] of order) {
        const t0 = performance.now();
        run();
        times[name].push(performance.now() - t0);
      }
    }
    return { outputs, times };
  };
  const warm = { data: new Uint8Array(64 * 64 * 4).fill(128), width: 64, height: 64 };
  for (const d of Object.values(sides)) d.detect(warm, { primitives: ['markers', 'quads'] });
  page.state = 'ready';
}

start().catch((error) => {
  page.state = 'error';
  page.error = String(error && error.message ? error.message : error);
  console.error(error);
});
"""


def export_web(ref: str, dest: Path) -> None:
    """``web/`` as it was at ``ref``, copied to ``dest`` (bench-paired's export)."""
    with exported_web(ref) as web:
        shutil.copytree(web, dest)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--old", default="main", help="git ref of the old web/ (main)")
    ap.add_argument("--new", help="git ref of the new web/ (default: the working tree)")
    ap.add_argument("--browser", default="chromium", choices=["chromium", "firefox", "webkit"])
    ap.add_argument("--renderer", choices=["swiftshader", "llvmpipe"],
                    help="Chromium: swiftshader (default) or llvmpipe")  # fmt: skip
    ap.add_argument("--frames", type=int, default=14, help="frames (spread over the set; 14)")
    ap.add_argument("--rounds", type=int, default=4, help="timed rounds per frame (4)")
    ap.add_argument("--dictionary", default="ARUCO_MIP_36h12")
    ap.add_argument("--json", type=Path, help="write the per-variant times here")
    args = ap.parse_args()

    frames = scenes(2, 2, 0)
    step = max(1, len(frames) // args.frames)
    frames = frames[::step][: args.frames]
    tmp = Path(tempfile.mkdtemp(prefix="pair-markers-"))
    try:
        root = tmp / "root"
        root.mkdir()
        export_web(args.old, root / "old")
        if args.new:
            export_web(args.new, root / "new")
        else:
            shutil.copytree(ROOT / "web", root / "new")
        (root / "pair.html").write_text(PAGE_HTML)
        (root / "pair.js").write_text(PAGE_SCRIPT)
        times: dict[str, list[float]] = {}
        mismatches = []
        renderer = args.renderer or ("swiftshader" if args.browser == "chromium" else None)
        harness = Harness(root=root, page="pair.html", browser=args.browser, renderer=renderer,
                          ready_timeout=120.0)  # fmt: skip
        with harness as h:
            renderer = h.info.renderer_string
            for _cond, s in frames:
                cam = s.camera.as_dict()
                out = h.call(
                    "run", h._async._blob(to_rgba(s.image)), s.image.shape[1], s.image.shape[0],
                    {"dictionary": args.dictionary, "camera": cam, "size": 1.0},
                    {"minAngle": 30, "maxAngle": 150, "minSide": 10, "window": 6}, args.rounds,
                )  # fmt: skip
                digest = {k: hashlib.sha256(json.dumps(v, sort_keys=True).encode()).hexdigest()
                          for k, v in out["outputs"].items()}  # fmt: skip
                if digest["old"] != digest["new"]:
                    mismatches.append(s.name)
                    o, n = out["outputs"]["old"], out["outputs"]["new"]
                    keys = [k for k in sorted(set(o) | set(n)) if o.get(k) != n.get(k)]
                    print(f"  {s.name} differs in {', '.join(keys)}:",
                          {k: (o.get(k), n.get(k)) for k in keys[:2]})  # fmt: skip
                same = "==" if digest["old"] == digest["new"] else "!="
                print(f"  {s.name}: {out['outputs']['new']['count']} markers, "
                      f"sha256 {digest['new'][:12]} {same} {digest['old'][:12]}")  # fmt: skip
                for k, v in out["times"].items():
                    times.setdefault(k, []).extend(v)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    med = {k: float(np.median(v)) for k, v in times.items()}
    print(f"\nRenderer: {renderer}; old = {args.old}, new = {args.new or 'working tree'}; "
          f"{len(frames)} frames × {args.rounds} rounds, dictionary {args.dictionary}")  # fmt: skip
    print("| variant | old ms | new ms | new ÷ old |")
    print("|---|---|---|---|")
    for v in ("lines", "quads", "markers"):
        o, n = med[f"old.{v}"], med[f"new.{v}"]
        print(f"| {v} | {o:.1f} | {n:.1f} | {n / o:.3f} |")
    for label, a, b in (("decode (markers − quads)", "markers", "quads"),
                        ("marker request (markers − lines)", "markers", "lines")):  # fmt: skip
        print(f"| {label} | {med['old.' + a] - med['old.' + b]:.1f} | "
              f"{med['new.' + a] - med['new.' + b]:.1f} | |")  # fmt: skip
    # paired per run: the decode's cost within one round, old and new
    for side in ("old", "new"):
        d = np.array(times[f"{side}.markers"]) - np.array(times[f"{side}.quads"])
        print(f"{side}: decode paired per round, median {np.median(d):.1f} ms")
    print(f"Load average: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"Outputs: {len(frames) - len(mismatches)}/{len(frames)} frames byte-identical")
    if args.json:
        args.json.write_text(json.dumps({"renderer": renderer, "times": times}))
    if mismatches:
        print("MISMATCH:", ", ".join(mismatches))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
