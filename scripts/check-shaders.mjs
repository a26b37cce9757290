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
let failed = 0;
const files = readdirSync(root).filter((f) => Object.keys(stages).some((e) => f.endsWith(e)));
for (const file of files.sort()) {
  const ext = file.slice(file.lastIndexOf('.'));
  const body = readFileSync(join(root, file), 'utf8');
  const prelude = shaderIncludes(body).map((name) => readFileSync(join(root, name), 'utf8'));
  const source = shaderHeader(defines, prelude.join('\n')) + body;
  const result = spawnSync('glslangValidator', ['--stdin', '-S', stages[ext]],
    { input: source, encoding: 'utf8' });
  if (result.status !== 0) {
    failed += 1;
    console.error(`${file}: FAILED\n${(result.stdout + result.stderr).replace(/stdin/g, file)}`);
  } else {
    console.log(`${file}: ok`);
  }
}
if (files.length === 0) {
  console.error(`no shaders found in ${root}`);
  process.exit(1);
}
process.exit(failed ? 1 : 0);
