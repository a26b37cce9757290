// The shader loader's pure half (web/lib/shaders.js): `// @include` resolved in place and
// recursively, each file once, an unknown name an error that says where; compile errors
// mapped back to the file and line they come from.
import assert from 'node:assert/strict';
import { existsSync, readdirSync, readFileSync } from 'node:fs';
import { dirname, join, relative } from 'node:path';
import { test } from 'node:test';
import { fileURLToPath } from 'node:url';
import {
  declaredUniforms, describeCompileError, resolveIncludes, shaderHeader, shaderIncludes,
} from '../../web/lib/shaders.js';

const files = {
  'main.frag': '// @include b.glsl\nvoid main() {\n  // @include a.glsl\n}\n',
  'a.glsl': 'float a() { return 1.0; }',
  'b.glsl': '// @include a.glsl\nfloat b() { return a(); }',
  'loop.glsl': '// @include loop.glsl\nint x;',
  'bad.frag': 'void f();\n// @include nowhere.glsl\n',
  'deep.frag': '// @include deep1.glsl\n',
  'deep1.glsl': '// @include deep2.glsl\nint one;',
  'deep2.glsl': 'int two;',
};
const read = (name) => files[name];

/** The source without its #line directives. */
const code = (source) => source.split('\n').filter((l) => !l.startsWith('#line')).join('\n');

test('an include is replaced in place by the file, and an include inside it too', () => {
  const { source, files: used } = resolveIncludes('deep.frag', read);
  assert.equal(code(source), 'int two;\nint one;\n');
  assert.deepEqual(used.map((f) => f.file), ['deep.frag', 'deep1.glsl', 'deep2.glsl']);
});

test('a file is included once: a later include of it stays a comment', () => {
  const { source } = resolveIncludes('main.frag', read);
  assert.equal(code(source),
    'float a() { return 1.0; }\nfloat b() { return a(); }\nvoid main() {\n  // @include a.glsl\n}\n');
  assert.equal(code(resolveIncludes('loop.glsl', read).source), '// @include loop.glsl\nint x;');
});

test('an unknown include throws, naming it and the line that includes it', () => {
  assert.throws(() => resolveIncludes('bad.frag', read),
    { name: 'ShaderError', message: 'unknown shader include "nowhere.glsl" (bad.frag:2)' });
  assert.throws(() => resolveIncludes('missing.frag', read), /unknown shader include "missing.frag"/);
});

test('#line directives give every line its own file and number', () => {
  const { source, files: used } = resolveIncludes('main.frag', read);
  // Walk the source as a GLSL ES 3.00 compiler numbers it: "#line n k" makes the next line n of
  // source string k.
  const seen = [];
  let file = 0;
  let line = 1;
  for (const text of source.split('\n')) {
    const directive = /^#line (\d+) (\d+)$/.exec(text);
    if (directive) {
      [line, file] = [Number(directive[1]), Number(directive[2])];
      continue;
    }
    seen.push([used[file].file, line, text]);
    line += 1;
  }
  for (const [name, number, text] of seen) {
    assert.equal(files[name].split('\n')[number - 1], text, `${name}:${number}`);
  }
  assert.deepEqual(seen.find(([, , t]) => t.startsWith('void main')).slice(0, 2), ['main.frag', 2]);
});

test('a compile error names the file and line it comes from, with the source around it', () => {
  const { files: used } = resolveIncludes('main.frag', read);
  const b = used.findIndex((f) => f.file === 'b.glsl');
  const error = describeCompileError('demo', used, `ERROR: ${b}:2: 'a' : no matching overload\n`);
  assert.equal(error.file, 'b.glsl');
  assert.equal(error.line, 2);
  assert.match(error.message, /^shader compile error in pass "demo" \(b\.glsl:2\): 'a' : no matching overload/);
  assert.match(error.message, / {3}2 \| float b\(\) \{ return a\(\); \}\n {5}\| \^+/);
  const plain = describeCompileError('demo', used, 'something odd');
  assert.equal(plain.line, null);
  assert.match(plain.message, /\(main\.frag\): something odd/);
});

test('the header: version first, then precision and defines', () => {
  const header = shaderHeader({ N: 4, NAME: 'x' }).split('\n');
  assert.equal(header[0], '#version 300 es');
  assert.ok(header.includes('#define N 4') && header.includes('#define NAME x'));
  assert.deepEqual(shaderIncludes('// @include a.glsl\nint x; // @include no\n  // @include b.glsl'),
    ['a.glsl', 'b.glsl']);
});

test('declared uniforms: every declaration, with its type, none from comments', () => {
  const found = declaredUniforms(`uniform isampler2D u_a;  // uniform float u_fake;
uniform highp int u_n;
/* uniform vec2 u_hidden; */
uniform JUMP_B_SAMPLER u_b;
#if X
uniform ivec2 u_size;
#endif`);
  assert.deepEqual([...found], [['u_a', 'isampler2D'], ['u_n', 'int'], ['u_b', 'JUMP_B_SAMPLER'],
    ['u_size', 'ivec2']]);
});

test('every shader of web/shaders resolves: its includes exist, each chunk is used', () => {
  const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..', 'web', 'shaders');
  const walk = (dir) => readdirSync(dir, { withFileTypes: true }).flatMap((e) =>
    (e.isDirectory() ? walk(join(dir, e.name)) : [relative(root, join(dir, e.name))]));
  const all = walk(root).filter((f) => /\.(frag|vert|glsl)$/.test(f));
  const readFile = (name) => (existsSync(join(root, name)) ? readFileSync(join(root, name), 'utf8')
    : undefined);
  const included = new Set();
  for (const file of all.filter((f) => !f.endsWith('.glsl'))) {
    resolveIncludes(file, readFile).files.slice(1).forEach((f) => included.add(f.file));
  }
  assert.deepEqual(all.filter((f) => f.endsWith('.glsl') && !included.has(f)), []);
});
