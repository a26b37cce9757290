// Shader sources: the header the loader prepends, `// @include` resolved in place, the
// uniforms a source declares, and compile errors that name the file and line. Pure functions
// (no WebGL, no fetch), so scripts/check-shaders.mjs and the node tests use the same code as
// the browser.
//
// A shader file holds only its body; `// @include NAME` on a line of its own is replaced by the
// file NAME (a path under web/shaders/, e.g. `common/packed.glsl`), resolved the same way, as
// three.js's resolveIncludes does. Each file is included once per shader: a later include of a
// file already included (a chunk that two others need) is left as it is, a comment. So a chunk
// includes what it needs, and any order of includes gives the same program. An unknown name
// throws. The resolved source carries `#line 1 k` directives (GLSL ES 3.00: the next line is
// line 1 of source string k), so a compiler's "ERROR: k:LINE:" names file k of `files`.

/** A line `// @include NAME`. */
const INCLUDE = /^[ \t]*\/\/ @include (\S+)[ \t]*$/;

export class ShaderError extends Error {
  constructor(message, details) {
    super(message);
    this.name = 'ShaderError';
    Object.assign(this, details);
  }
}

/** The `#version`, precision and `#define` lines prepended to every shader. */
export function shaderHeader(defines = {}) {
  const lines = ['#version 300 es', 'precision highp float;', 'precision highp int;',
    'precision highp sampler2D;', 'precision highp usampler2D;', 'precision highp isampler2D;'];
  for (const [key, value] of Object.entries(defines)) {
    lines.push(`#define ${key} ${value}`);
  }
  return lines.join('\n') + '\n';
}

/** The names a shader text includes directly (its `// @include NAME` lines), in order. */
export function shaderIncludes(text) {
  return text.split('\n').map((line) => INCLUDE.exec(line)).filter(Boolean).map((m) => m[1]);
}

/**
 * Resolves the includes of shader `file` in place and recursively; `read(name)` returns the
 * text of a file, or undefined when there is none (then this throws a ShaderError naming it
 * and where it was included). Returns `{file, source, files}`: `files[k]` = {file, body} is
 * source string k of `source` (0: `file` itself).
 */
export function resolveIncludes(file, read) {
  const files = [];
  const included = new Set();
  const expand = (name, from) => {
    const body = read(name);
    if (typeof body !== 'string') {
      throw new ShaderError(`unknown shader include "${name}"` +
        (from ? ` (${from.file}:${from.line})` : ''), { file: from ? from.file : name,
        line: from ? from.line : null, include: name });
    }
    const k = files.length;
    files.push({ file: name, body });
    included.add(name);
    const out = [`#line 1 ${k}`];
    body.split('\n').forEach((line, i) => {
      const match = INCLUDE.exec(line);
      if (!match || included.has(match[1])) {
        out.push(line);
        return;
      }
      out.push(expand(match[1], { file: name, line: i + 1 }), `#line ${i + 2} ${k}`);
    });
    return out.join('\n');
  };
  const source = expand(file, null);
  return { file, source, files };
}

/** Every file a shader needs: `file` and, recursively, what it includes (fetched by `load`). */
export async function loadShaderFiles(file, load) {
  const texts = new Map();
  const visit = async (name) => {
    if (texts.has(name)) return;
    const pending = load(name).then((text) => {
      texts.set(name, text);
      return Promise.all(shaderIncludes(text).map(visit));
    });
    texts.set(name, pending);
    await pending;
  };
  await visit(file);
  return texts;
}

/**
 * The uniforms a shader source declares (`uniform TYPE NAME…;`), active or not, as a Map of
 * name → type: the compiler drops a declared uniform that the program does not use, so
 * reflection alone cannot tell "declared but unused" from "not declared".
 */
export function declaredUniforms(source) {
  const names = new Map();
  const code = source.replace(/\/\*[\s\S]*?\*\//g, '').replace(/\/\/.*$/gm, '');
  const declaration = /\buniform\s+(?:(?:lowp|mediump|highp)\s+)?(\w+)\s+(\w+)/g;
  for (const match of code.matchAll(declaration)) names.set(match[2], match[1]);
  return names;
}

/**
 * Formats a compile log with the numbered source and a marker under the failing line: the
 * file and line of the first error (source string k of `files`, see resolveIncludes).
 */
export function describeCompileError(passName, files, log) {
  const match = /ERROR:\s*(\d+):(\d+):\s*(.*)/.exec(log);
  const where = match && files[Number(match[1])] ? files[Number(match[1])] : files[0];
  const line = match ? Number(match[2]) : null;
  const reason = match ? match[3].trim() : log.trim();
  const lines = where.body.split('\n');
  let excerpt = '';
  if (line !== null && line >= 1 && line <= lines.length) {
    const from = Math.max(1, line - 2);
    const to = Math.min(lines.length, line + 2);
    for (let i = from; i <= to; i++) {
      excerpt += `${String(i).padStart(4)} | ${lines[i - 1]}\n`;
      if (i === line) excerpt += `     | ${'^'.repeat(Math.max(1, lines[i - 1].trim().length))}\n`;
    }
  }
  const at = line !== null ? `${where.file}:${line}` : where.file;
  return {
    message: `shader compile error in pass "${passName}" (${at}): ${reason}` +
      (excerpt ? `\n${excerpt}` : ''),
    file: where.file,
    line,
    reason,
  };
}
