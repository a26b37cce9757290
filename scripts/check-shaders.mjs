// Validates every shader in web/shaders/ with glslangValidator, after prepending the same
// header the runtime loader prepends (web/lib/gl.js), so the files are checked as they run.
import { execFileSync, spawnSync } from 'node:child_process';
import { readdirSync, readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { shaderHeader, shaderIncludes } from '../web/lib/gl.js';
import { PYRAMID_DEFINES } from '../web/lib/histopyramid.js';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', 'web', 'shaders');
const stages = { '.frag': 'frag', '.vert': 'vert' };

try {
  execFileSync('glslangValidator', ['--version'], { stdio: 'ignore' });
} catch {
  console.error('glslangValidator not found: install it with `apt-get install glslang-tools`');
  process.exit(2);
}

// Defines that some passes expect from the loader; values only need to be valid.
const defines = {
  ANGLE_BINS: 32, NODE_WIDTH: 1024, NODE_SHIFT: 10, OUT_SHIFT: 8, DIR_BUCKETS: 64, LONG_CAP: 256, BLUR: 2, JUMPS: 2, ...PYRAMID_DEFINES,
};
// Files the loader compiles more than once, with a define choosing a path (`#if`): each variant
// besides the default is checked too.
const variants = {
  'pyramid.frag': [{ PYRAMID_BASE: 1 }, { PYRAMID_BASE: 2 }],
  'merge_reach.frag': [{ REACH_STAGE: 1 }],
};
let failed = 0;
const files = readdirSync(root).filter((f) => Object.keys(stages).some((e) => f.endsWith(e)));
for (const file of files.sort()) {
  const ext = file.slice(file.lastIndexOf('.'));
  const body = readFileSync(join(root, file), 'utf8');
  const prelude = shaderIncludes(body).map((name) => readFileSync(join(root, name), 'utf8'));
  for (const extra of [{}, ...(variants[file] || [])]) {
    const label = Object.keys(extra).length ? `${file} (${JSON.stringify(extra)})` : file;
    const source = shaderHeader({ ...defines, ...extra }, prelude.join('\n')) + body;
    const result = spawnSync('glslangValidator', ['--stdin', '-S', stages[ext]],
      { input: source, encoding: 'utf8' });
    if (result.status !== 0) {
      failed += 1;
      console.error(`${label}: FAILED\n${(result.stdout + result.stderr).replace(/stdin/g, file)}`);
    } else {
      console.log(`${label}: ok`);
    }
  }
}
if (files.length === 0) {
  console.error(`no shaders found in ${root}`);
  process.exit(1);
}
process.exit(failed ? 1 : 0);
