// The marker stage's pure parts: code rotations, the pose, the dedupe, the options.
import assert from 'node:assert/strict';
import { test } from 'node:test';
import {
  cameraFromFov, codeRotations, dedupeMarkers, validateMarkerOptions,
} from '../../web/lib/markers.js';
import { markerObjectPoints, markerPose, rodrigues } from '../../web/lib/pose.js';

test('a code turned four quarter turns counter-clockwise comes back to itself', () => {
  // 4×4 code 0x8000: only the top-left cell white; a quarter turn counter-clockwise (numpy's
  // rot90) takes it to the bottom-left, i.e. bit 4 (row 3, column 0) of 16 from the top.
  const words = codeRotations('8000', 4);
  assert.deepEqual(words.filter((_, i) => i % 2 === 1), [0, 0, 0, 0]); // no bits above 32
  assert.equal(words[0], 0x8000);
  assert.equal(words[2], 1 << (15 - 12)); // row 3, column 0
  assert.equal(words[4], 1); // bottom-right
  assert.equal(words[6], 1 << (15 - 3)); // top-right
});

test('the pose of exact corners is the pose they were projected from', () => {
  const cam = cameraFromFov(640, 480, 60);
  const R = rodrigues([2.6, 0.4, -0.3]);
  const t = [0.05, -0.02, 0.6];
  const corners = markerObjectPoints(0.1).map((p) => {
    const X = [0, 1, 2].map((i) => R[i][0] * p[0] + R[i][1] * p[1] + R[i][2] * p[2] + t[i]);
    return [cam.fx * X[0] / X[2] + cam.cx, cam.fy * X[1] / X[2] + cam.cy];
  });
  const pose = markerPose(corners, 0.1, cam);
  pose.rotation.forEach((v, k) => assert.ok(Math.abs(v - R[Math.floor(k / 3)][k % 3]) < 1e-8));
  pose.translation.forEach((v, k) => assert.ok(Math.abs(v - t[k]) < 1e-9));
  assert.ok(pose.reprojection < 1e-6);
});

test('a marker found twice is kept once; two markers apart are both kept', () => {
  const square = (x, y, s) => [x, y, x + s, y, x + s, y + s, x, y + s];
  const corners = new Float32Array([...square(10, 10, 50), ...square(11, 10, 49),
    ...square(200, 10, 50)]);
  const kept = dedupeMarkers(corners, new Int32Array([7, 7, 7]), new Int32Array([1, 0, 0]));
  assert.deepEqual(kept, [1, 2]); // the one with fewer corrected bits, and the far one
});

test('bad marker options are named', () => {
  assert.throws(() => validateMarkerOptions({ dictionary: '7X7_50' }), /marker option "dictionary"/);
  assert.throws(() => validateMarkerOptions({ window: 9 }), /marker option "window" must be in/);
  assert.throws(() => validateMarkerOptions({ camera: { fx: 1, fy: 1, cx: 0 } }), /camera\.cy/);
  assert.equal(validateMarkerOptions({}).dictionary, '4X4_50');
});
