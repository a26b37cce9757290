// The pass tables (web/lib/passes.js, primitives.js, markers.js) against the shader folder: every
// pass has a unique name and a file that exists, laid out by stage.
import assert from 'node:assert/strict';
import { existsSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { test } from 'node:test';
import { fileURLToPath } from 'node:url';
import {
  NODE_SHIFT, NODE_WIDTH, OUT_SHIFT, OUT_WIDTH, PASSES, pyramidPasses, SHADER_CONSTANTS,
} from '../../web/lib/passes.js';
import { MARKER_PASSES } from '../../web/lib/markers.js';
import { PRIMITIVE_PASSES } from '../../web/lib/primitives.js';
import { VIEWS } from '../../web/lib/views.js';

const shaders = join(dirname(fileURLToPath(import.meta.url)), '..', '..', 'web', 'shaders');

test('every pass has a unique name and an existing shader file', () => {
  const all = [...PASSES, ...PRIMITIVE_PASSES, ...MARKER_PASSES];
  assert.equal(new Set(all.map((p) => p.name)).size, all.length);
  for (const pass of all) {
    assert.ok(existsSync(join(shaders, pass.file)), `${pass.name}: ${pass.file}`);
    if (pass.vertexFile) assert.ok(existsSync(join(shaders, pass.vertexFile)), pass.name);
  }
  for (const [name, view] of Object.entries(VIEWS)) {
    assert.ok(existsSync(join(shaders, view.file)), `${name}: ${view.file}`);
    assert.match(view.file, /^views\//);
  }
});

test('the detector passes are in the order of the talk, each in its stage folder', () => {
  const folders = PASSES.map((p) => p.file.split('/')[0]).filter((f) => /^\d-/.test(f));
  assert.deepEqual([...new Set(folders)],
    ['1-luminance', '2-atoms', '3-segment-map', '4-scan', '5-line-list']);
  assert.deepEqual(folders, [...folders].sort());
  for (const pass of PASSES.filter((p) => p.name.startsWith('merge.'))) {
    assert.match(pass.file, /^5-line-list\/merge\/merge_/);
  }
  for (const pass of [...PRIMITIVE_PASSES, ...MARKER_PASSES]) {
    assert.match(pass.file, /^(6-primitives|common\/histopyramid)\//);
  }
  const pyramid = pyramidPasses(Object.fromEntries(PASSES.map((p) => [p.name, p])));
  assert.deepEqual([pyramid.base.name, pyramid.level.name, pyramid.top.name],
    ['pyramid.base', 'pyramid', 'pyramid.top']);
});

test('a file compiled twice is told apart by its defines', () => {
  for (const table of [PASSES, PRIMITIVE_PASSES, MARKER_PASSES]) {
    const byFile = new Map();
    for (const pass of table) byFile.set(pass.file, [...(byFile.get(pass.file) || []), pass]);
    for (const [file, passes] of byFile) {
      const variants = new Set(passes.map((p) => JSON.stringify(p.defines || {})));
      assert.equal(variants.size, passes.length, `${file}: ${passes.map((p) => p.name)}`);
    }
  }
});

test('the layout constants the shaders are compiled with', () => {
  assert.equal(2 ** NODE_SHIFT, NODE_WIDTH);
  assert.equal(2 ** OUT_SHIFT, OUT_WIDTH);
  assert.equal(SHADER_CONSTANTS.NODE_WIDTH, NODE_WIDTH);
  assert.equal(SHADER_CONSTANTS.OUT_SHIFT, OUT_SHIFT);
  assert.ok(Object.isFrozen(SHADER_CONSTANTS));
});
