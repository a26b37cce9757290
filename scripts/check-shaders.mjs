// Validates every shader in web/shaders/ with glslangValidator, as the loader compiles it: the
// same header (web/lib/shaders.js shaderHeader), the includes resolved in place by the same
// code (resolveIncludes), and each variant the library compiles — the defines of the pass
// tables (web/lib/passes.js, primitives.js, markers.js), and each value of the defines the loader
// chooses at run time (BLUR from the options, COVER_BLOCK from the GPU). Every chunk (.glsl)
// must be included by some checked file, and compile on its own: it includes what it needs.
import { execFileSync, spawnSync } from 'node:child_process';
import { existsSync, readdirSync, readFileSync } from 'node:fs';
import { dirname, join, relative } from 'node:path';
import { fileURLToPath } from 'node:url';
import { PYRAMID_DEFINES } from '../web/lib/histopyramid.js';
import { PASSES, SHADER_CONSTANTS } from '../web/lib/passes.js';
import { MARKER_PASSES } from '../web/lib/markers.js';
import { PRIMITIVE_PASSES } from '../web/lib/primitives.js';
import { resolveIncludes, shaderHeader } from '../web/lib/shaders.js';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', 'web', 'shaders');
const stages = { '.frag': 'frag', '.vert': 'vert' };

try {
  execFileSync('glslangValidator', ['--version'], { stdio: 'ignore' });
} catch {
  console.error('glslangValidator not found: install it with `apt-get install glslang-tools`');
  process.exit(2);
}

// Defines that the loader always gives; values only need to be valid.
const defines = { ANGLE_BINS: 32, BLUR: 2, ...SHADER_CONSTANTS, ...PYRAMID_DEFINES };
// Defines the loader picks at run time: every value is checked where a file uses the name.
const chosen = { BLUR: [0, 1, 2], COVER_BLOCK: [1, 8] };

/** Every file under `dir`, as paths relative to the shader root, sorted. */
function walk(dir) {
  return readdirSync(dir, { withFileTypes: true }).flatMap((entry) => {
    const path = join(dir, entry.name);
    return entry.isDirectory() ? walk(path) : [relative(root, path)];
  }).sort();
}

const read = (name) => {
  const path = join(root, name);
  return existsSync(path) ? readFileSync(path, 'utf8') : undefined;
};

// The variants of each file: the defines of every pass that compiles it.
const variants = new Map();
for (const pass of [...PASSES, ...PRIMITIVE_PASSES, ...MARKER_PASSES]) {
  const list = variants.get(pass.file) || [];
  const extra = pass.defines || {};
  if (!list.some((v) => JSON.stringify(v) === JSON.stringify(extra))) list.push(extra);
  variants.set(pass.file, list);
}

const all = walk(root);
const programs = all.filter((f) => Object.keys(stages).some((e) => f.endsWith(e)));
const included = new Set();
let failed = 0;
for (const file of programs) {
  const ext = file.slice(file.lastIndexOf('.'));
  let resolved;
  try {
    resolved = resolveIncludes(file, read);
  } catch (error) {
    failed += 1;
    console.error(`${file}: FAILED\n${error.message}`);
    continue;
  }
  resolved.files.slice(1).forEach((f) => included.add(f.file));
  let sets = variants.get(file) || [{}];
  for (const [name, values] of Object.entries(chosen)) {
    if (!new RegExp(`\\b${name}\\b`).test(resolved.source)) continue;
    sets = sets.flatMap((set) => values.map((value) => ({ ...set, [name]: value })));
  }
  for (const extra of sets) {
    const label = Object.keys(extra).length ? `${file} (${JSON.stringify(extra)})` : file;
    const source = shaderHeader({ ...defines, ...extra }) + resolved.source;
    const result = spawnSync('glslangValidator', ['--stdin', '-S', stages[ext]],
      { input: source, encoding: 'utf8' });
    if (result.status !== 0) {
      failed += 1;
      // "ERROR: k:LINE:" names source string k: the files of the resolved shader.
      const log = (result.stdout + result.stderr)
        .replace(/(ERROR|WARNING): (\d+):(\d+):/g, (m, kind, k, line) =>
          `${kind}: ${(resolved.files[Number(k)] || { file: `string ${k}` }).file}:${line}:`)
        .replace(/stdin/g, file);
      console.error(`${label}: FAILED\n${log}`);
    } else {
      console.log(`${label}: ok`);
    }
  }
}
if (programs.length === 0) {
  console.error(`no shaders found in ${root}`);
  process.exit(1);
}
// A chunk includes what it needs: each compiles on its own (with its includes and an empty
// main), except a template that its includer completes.
const TEMPLATES = {
  'common/pointer_jump.glsl': 'the includer defines JUMP_B, JUMP_B_SAMPLER, jumpTexel, absorb',
};
for (const chunk of all.filter((f) => f.endsWith('.glsl'))) {
  if (!included.has(chunk)) {
    failed += 1;
    console.error(`${chunk}: FAILED\nincluded by no shader, so never checked`);
  }
  if (TEMPLATES[chunk]) continue;
  const source = `${shaderHeader({ ...defines, JUMPS: 2 })}${resolveIncludes(chunk, read).source}
void main() {}
`;
  const result = spawnSync('glslangValidator', ['--stdin', '-S', 'frag'],
    { input: source, encoding: 'utf8' });
  if (result.status !== 0) {
    failed += 1;
    console.error(`${chunk} (alone): FAILED, it does not include all it needs\n${result.stdout}`);
  } else {
    console.log(`${chunk} (alone): ok`);
  }
}
process.exit(failed ? 1 : 0);
