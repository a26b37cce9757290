// The integer tables the passes share (web/lib/tables.js), computed as harness/reference/common.py
// computes them (tests/test_detector.py compares both sides in the browser).
import assert from 'node:assert/strict';
import { test } from 'node:test';
import {
  binVectors, FAR, FIXED_ONE, layerOffsets, sectorBoundaries, unpackPair,
} from '../../web/lib/tables.js';

test('sector boundaries are fixed-point unit vectors at j·360°/bins, rounded half to even', () => {
  for (const bins of [8, 16, 24, 64]) {
    const b = sectorBoundaries(bins);
    assert.equal(b.length, bins);
    assert.deepEqual(b[0], [FIXED_ONE, 0]);
    b.forEach(([c, s], j) => {
      const a = (2 * Math.PI * j) / bins;
      assert.ok(Math.abs(c - Math.cos(a) * FIXED_ONE) <= 0.5, `${bins}/${j}`);
      assert.ok(Math.abs(s - Math.sin(a) * FIXED_ONE) <= 0.5, `${bins}/${j}`);
      assert.ok(Number.isInteger(c) && Number.isInteger(s));
    });
  }
  assert.deepEqual(sectorBoundaries(8)[1], [11585, 11585]); // 16384 / √2 = 11585.24
});

test('the first ring of a layer: neighbours under 90° off its direction, axis steps first', () => {
  // 8 bins: layer 0 points at 45°, layer 1 at 90° (y down).
  const layers = layerOffsets(8, 0);
  assert.deepEqual(layers[0], [[1, 0], [0, 1], [1, 1]]);
  assert.deepEqual(layers[1], [[0, 1], [-1, 1], [1, 1]]);
});

test('the fill-in rings add the 2r + 1 offsets nearest in angle; layers are padded with FAR', () => {
  for (const [bins, gap] of [[16, 1], [24, 2], [64, 3]]) {
    const layers = layerOffsets(bins, gap);
    const width = layers[0].length;
    assert.equal(layers.length, bins);
    for (const [k, layer] of layers.entries()) {
      assert.equal(layer.length, width);
      const real = layer.filter(([dx]) => dx !== FAR);
      const byRing = (r) => real.filter(([dx, dy]) => Math.max(Math.abs(dx), Math.abs(dy)) === r);
      for (let r = 2; r <= gap + 1; r++) assert.equal(byRing(r).length, 2 * r + 1, `${bins}/${k}`);
      assert.ok(layer.slice(real.length).every(([dx, dy]) => dx === FAR && dy === FAR));
      const direction = ((k + 1) * 360) / bins;
      for (const [dx, dy] of byRing(1)) {
        const off = Math.abs((((Math.atan2(dy, dx) * 180) / Math.PI - direction + 540) % 360) - 180);
        assert.ok(off < 90, `${bins}/${k}: (${dx}, ${dy}) is ${off}° off`);
      }
    }
  }
});

test('bin axes are fixed point at 2(j + ½)·Δ, layer directions float32 at (k + 1)·Δ', () => {
  const { axes, layers } = binVectors(16);
  assert.equal(axes.length, 16);
  axes.forEach(([c, s], j) => {
    const a = (2 * (j + 0.5) * 2 * Math.PI) / 16;
    assert.ok(Math.abs(c - Math.cos(a) * FIXED_ONE) <= 0.5);
    assert.ok(Math.abs(s - Math.sin(a) * FIXED_ONE) <= 0.5);
  });
  layers.forEach(([c, s], k) => {
    assert.equal(c, Math.fround(Math.cos(((k + 1) * 2 * Math.PI) / 16)));
    assert.equal(s, Math.fround(Math.sin(((k + 1) * 2 * Math.PI) / 16)));
  });
});

test('unpackPair sign-extends both halves of a packed pair', () => {
  const pack = (high, low) => (high << 16) | (low & 0xffff);
  for (const [high, low] of [[0, 0], [5, -3], [-3, 5], [-32768, 32767], [1442, -1442]]) {
    assert.deepEqual(unpackPair(pack(high, low)), [high, low]);
  }
});
