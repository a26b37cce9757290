// WebGL2 plumbing for the Line Segment Maps pipeline: shader loading with readable errors,
// named textures and framebuffers, and "a pass is a value" (one fragment shader, named inputs,
// named outputs, run with per-call uniforms).

/**
 * Prepended to every shader file, so the files themselves hold only the body. `prelude` is the
 * text of the files the body names with `// @include NAME` (shared functions); it goes before
 * `#line 1`, so compile errors in the body carry the body file's own line numbers.
 */
export function shaderHeader(defines = {}, prelude = '') {
  const lines = ['#version 300 es', 'precision highp float;', 'precision highp int;',
    'precision highp sampler2D;', 'precision highp usampler2D;', 'precision highp isampler2D;'];
  for (const [key, value] of Object.entries(defines)) {
    lines.push(`#define ${key} ${value}`);
  }
  return lines.join('\n') + '\n' + prelude + '\n#line 1\n';
}

/** The files a shader body includes with `// @include NAME` lines. */
export function shaderIncludes(body) {
  return [...body.matchAll(/^\/\/ @include (\S+)\s*$/gm)].map((m) => m[1]);
}

const VERTEX_SOURCE = `#version 300 es
// One triangle that covers the viewport; the fragment shaders use gl_FragCoord only.
void main() {
  vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
`;

// The vertex shader of a `counted` pass: a rectangle (two triangles: a single one would reach
// past the rows on one side) over the rows of the viewport that hold the first elements of a
// list — as many as the top of a HistoPyramid counts, at most u_countCap, u_rowWidth a row,
// u_rowsPer rows each — so the GPU decides how much is drawn, with no read-back (see `run`'s
// `target.count`).
const COUNTED_VERTEX = {
  file: '(counted vertex)',
  prelude: '',
  body: `uniform isampler2D u_countPyramid;
uniform ivec2 u_countTop;  // its top texel (histopyramid.js: the pyramid's top)
uniform int u_countLevel;  // and that texel's mip
uniform int u_countCap;
uniform int u_rowWidth;
uniform int u_rowsPer;
uniform int u_targetRows;  // the viewport's height
void main() {
  ivec4 top = texelFetch(u_countPyramid, u_countTop, u_countLevel);
  int count = min(top.x + top.y + top.z + top.w, u_countCap);
  int rows = min(max(1, (count + u_rowWidth - 1) / u_rowWidth) * u_rowsPer, u_targetRows);
  float h = float(rows) / float(u_targetRows);
  // Corners (0, 0), (1, 0), (0, 1) and (0, 1), (1, 0), (1, 1) of the unit square.
  int v = gl_VertexID < 3 ? gl_VertexID : 6 - gl_VertexID;
  vec2 p = vec2(float(v & 1), float(v >> 1));
  gl_Position = vec4(p.x * 2.0 - 1.0, p.y * 2.0 * h - 1.0, 0.0, 1.0);
}
`,
};
const COUNT_INTS = ['u_countTop', 'u_countLevel', 'u_countCap', 'u_rowWidth', 'u_rowsPer', 'u_targetRows'];

export class ShaderError extends Error {
  constructor(message, details) {
    super(message);
    this.name = 'ShaderError';
    Object.assign(this, details);
  }
}

/**
 * The WebGL context is lost (GPU process crash, driver reset, WEBGL_lose_context): draws are
 * no-ops and read-backs zeros, so the detector throws this instead of returning empty results.
 * `restored` is true once the browser has given the context back: its resources are gone and
 * a new detector is needed.
 */
export class ContextLostError extends Error {
  constructor(message, { restored = false } = {}) {
    super(message);
    this.name = 'ContextLostError';
    this.restored = restored;
  }
}

export class CapabilityError extends Error {
  constructor(message) {
    super(message);
    this.name = 'CapabilityError';
  }
}

/** Shader files live beside this module in ../shaders/, one file per pass. */
export function shaderUrl(file) {
  return new URL(`../shaders/${file}`, import.meta.url).href;
}

const sourceCache = new Map();

/** Fetches a shader body and the text of the files it includes: `{body, prelude}`. */
export async function fetchShader(file) {
  const body = await fetchShaderSource(file);
  const included = await Promise.all(shaderIncludes(body).map(fetchShaderSource));
  return { body, prelude: included.join('\n') };
}

/** Fetches the body of a shader file (cached per URL). */
export async function fetchShaderSource(file) {
  const url = shaderUrl(file);
  if (!sourceCache.has(url)) {
    sourceCache.set(url, fetch(url).then(async (response) => {
      if (!response.ok) {
        throw new ShaderError(`cannot load shader ${file}: HTTP ${response.status}`, { file, url });
      }
      return response.text();
    }).catch((error) => {
      sourceCache.delete(url);
      throw error;
    }));
  }
  return sourceCache.get(url);
}

/**
 * Formats a compile log with the numbered source and a marker under the failing line.
 * Line numbers are those of the shader file: the header ends in `#line 1`.
 */
export function describeCompileError(passName, file, body, log) {
  const match = /ERROR:\s*\d+:(\d+):\s*(.*)/.exec(log);
  const line = match ? Number(match[1]) : null;
  const reason = match ? match[2].trim() : log.trim();
  const lines = body.split('\n');
  let excerpt = '';
  if (line !== null) {
    const from = Math.max(1, line - 2);
    const to = Math.min(lines.length, line + 2);
    for (let i = from; i <= to; i++) {
      excerpt += `${String(i).padStart(4)} | ${lines[i - 1]}\n`;
      if (i === line) excerpt += `     | ${'^'.repeat(Math.max(1, lines[i - 1].trim().length))}\n`;
    }
  }
  const where = line !== null ? `${file}:${line}` : file;
  return {
    message: `shader compile error in pass "${passName}" (${where}): ${reason}` +
      (excerpt ? `\n${excerpt}` : ''),
    line,
    reason,
  };
}

function compileShader(gl, type, source, passName, file, body) {
  const shader = gl.createShader(type);
  gl.shaderSource(shader, source);
  gl.compileShader(shader);
  if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) {
    const log = gl.getShaderInfoLog(shader) || '(no log)';
    gl.deleteShader(shader);
    if (gl.isContextLost()) {
      throw new ShaderError(`WebGL context lost while compiling pass "${passName}"`,
        { pass: passName, file });
    }
    const described = describeCompileError(passName, file, body, log);
    throw new ShaderError(described.message,
      { pass: passName, file, line: described.line, log });
  }
  return shader;
}

/**
 * Compiles and links one pass's program. Fails at start-up, with the pass name and file line.
 * The vertex shader is the full-screen triangle unless `vertex` ({file, body, prelude}) gives
 * one (point scatters), which gets the same header and defines.
 */
export function createProgram(gl, passName, file, body, defines = {}, prelude = '',
  vertex = null) {
  const vertexShader = vertex
    ? compileShader(gl, gl.VERTEX_SHADER, shaderHeader(defines, vertex.prelude) + vertex.body,
      passName, vertex.file, vertex.body)
    : compileShader(gl, gl.VERTEX_SHADER, VERTEX_SOURCE, passName, '(vertex)', VERTEX_SOURCE);
  const fragment = compileShader(gl, gl.FRAGMENT_SHADER, shaderHeader(defines, prelude) + body,
    passName, file, body);
  const program = gl.createProgram();
  gl.attachShader(program, vertexShader);
  gl.attachShader(program, fragment);
  gl.linkProgram(program);
  gl.deleteShader(vertexShader);
  gl.deleteShader(fragment);
  if (!gl.getProgramParameter(program, gl.LINK_STATUS)) {
    const log = gl.getProgramInfoLog(program);
    gl.deleteProgram(program);
    throw new ShaderError(`shader link error in pass "${passName}" (${file}): ${log}`,
      { pass: passName, file, log });
  }
  return program;
}

/** Texture formats by name: [internalFormat, format, type, filterable]. */
export const FORMATS = {
  rgba8: ['RGBA8', 'RGBA', 'UNSIGNED_BYTE'],
  rgba8ui: ['RGBA8UI', 'RGBA_INTEGER', 'UNSIGNED_BYTE'],
  r32f: ['R32F', 'RED', 'FLOAT'],
  rg32f: ['RG32F', 'RG', 'FLOAT'],
  rgba32f: ['RGBA32F', 'RGBA', 'FLOAT'],
  r32i: ['R32I', 'RED_INTEGER', 'INT'],
  rg32i: ['RG32I', 'RG_INTEGER', 'INT'],
  rgba32i: ['RGBA32I', 'RGBA_INTEGER', 'INT'],
  r32ui: ['R32UI', 'RED_INTEGER', 'UNSIGNED_INT'],
  rgba32ui: ['RGBA32UI', 'RGBA_INTEGER', 'UNSIGNED_INT'],
};

/** A named 2D texture, nearest-sampled, clamped: the passes read it with texelFetch. */
export function createTexture(gl, name, width, height, format) {
  const spec = FORMATS[format];
  if (!spec) throw new Error(`texture "${name}": unknown format "${format}"`);
  const texture = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, texture);
  gl.texStorage2D(gl.TEXTURE_2D, 1, gl[spec[0]], width, height);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
  gl.bindTexture(gl.TEXTURE_2D, null);
  return { name, texture, width, height, format, spec };
}

export function deleteTexture(gl, tex) {
  if (tex) gl.deleteTexture(tex.texture);
}

/** A framebuffer over one or more textures of the same size (multiple render targets). */
export function createTarget(gl, name, textures) {
  const framebuffer = gl.createFramebuffer();
  gl.bindFramebuffer(gl.FRAMEBUFFER, framebuffer);
  const attachments = textures.map((tex, i) => {
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0 + i, gl.TEXTURE_2D,
      tex.texture, 0);
    return gl.COLOR_ATTACHMENT0 + i;
  });
  gl.drawBuffers(attachments);
  const status = gl.checkFramebufferStatus(gl.FRAMEBUFFER);
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  if (status !== gl.FRAMEBUFFER_COMPLETE) {
    throw new CapabilityError(`framebuffer "${name}" is incomplete (status 0x${status.toString(16)}` +
      `; formats ${textures.map((t) => t.format).join(', ')})`);
  }
  const { width, height } = textures[0];
  return { name, framebuffer, textures, width, height };
}

export function deleteTarget(gl, target) {
  if (target) gl.deleteFramebuffer(target.framebuffer);
}

/**
 * A pass: one fragment program with named sampler inputs. `run(target, inputs, uniforms)` draws
 * a full-screen triangle into `target`. Uniform setters are chosen by JS type: number → float
 * unless the name is listed in `ints`; arrays of 2–4 numbers → vecN / ivecN; names in `arrays`
 * → int arrays. With a `vertex` shader ({file, body, prelude}), `run(…, {points, clear})`
 * instead clears the target's first buffer to `clear` (an Int32Array) and draws `points`
 * gl.POINTS (a scatter: the vertex shader places each point by gl_VertexID). A `counted` pass
 * draws only the rows of its target that hold the first elements of a list, as counted on the
 * GPU: its target must carry `count` = {pyramid (a HistoPyramid texture), top (its top texel:
 * {x, y, lod}, see histopyramid.js), cap, rowWidth, rowsPer} (rows drawn:
 * ⌈min(count, cap) / rowWidth⌉ · rowsPer, at most the target's height).
 */
export function createPass(gl, {
  name, file, body, prelude = '', defines = {}, inputs = [], ints = [], arrays = [],
  vertex = null, counted = false,
}) {
  const program = createProgram(gl, name, file, body, defines, prelude,
    counted ? COUNTED_VERTEX : vertex);
  const arrayNames = new Set(arrays);
  // Sampler i reads texture unit i, set once: a sampler uniform set on every draw makes the
  // driver rebind the program's textures each time. (The caller's program is restored: the
  // context may be the page's own.)
  const callerProgram = gl.getParameter(gl.CURRENT_PROGRAM);
  gl.useProgram(program);
  inputs.forEach((input, unit) => gl.uniform1i(gl.getUniformLocation(program, input), unit));
  if (counted) gl.uniform1i(gl.getUniformLocation(program, 'u_countPyramid'), inputs.length);
  gl.useProgram(callerProgram);
  const intNames = new Set(counted ? [...ints, ...COUNT_INTS] : ints);
  const uniformLocations = new Map();
  const lastValues = new Map();
  const location = (uniform) => {
    if (!uniformLocations.has(uniform)) {
      uniformLocations.set(uniform, gl.getUniformLocation(program, uniform));
    }
    return uniformLocations.get(uniform);
  };
  return {
    name,
    file,
    program,
    run(target, textures = {}, uniforms = {}, scatter = null) {
      gl.useProgram(program);
      gl.bindFramebuffer(gl.FRAMEBUFFER, target ? target.framebuffer : null);
      const width = target ? target.width : gl.drawingBufferWidth;
      const height = target ? target.height : gl.drawingBufferHeight;
      // A target may be a rectangle of its framebuffer (x, y: a HistoPyramid's atlas).
      gl.viewport(target && target.x ? target.x : 0, target && target.y ? target.y : 0, width,
        height);
      inputs.forEach((input, unit) => {
        const tex = textures[input];
        if (!tex) throw new Error(`pass "${name}": input "${input}" is missing`);
        gl.activeTexture(gl.TEXTURE0 + unit);
        gl.bindTexture(gl.TEXTURE_2D, tex.texture);
      });
      if (counted) {
        const c = target && target.count;
        if (!c) throw new Error(`pass "${name}": a counted pass needs target.count`);
        gl.activeTexture(gl.TEXTURE0 + inputs.length);
        gl.bindTexture(gl.TEXTURE_2D, c.pyramid.texture);
        uniforms = { ...uniforms, u_countTop: [c.top.x, c.top.y], u_countLevel: c.top.lod,
          u_countCap: c.cap,
          u_rowWidth: c.rowWidth, u_rowsPer: c.rowsPer, u_targetRows: height };
      }
      for (const [uniform, value] of Object.entries(uniforms)) {
        const loc = location(uniform);
        if (loc === null) continue;
        // A uniform keeps its value in the program: set it only when it changes.
        const key = typeof value === 'number' ? value : Array.from(value).join();
        if (lastValues.get(uniform) === key) continue;
        lastValues.set(uniform, key);
        const isInt = intNames.has(uniform);
        if (arrayNames.has(uniform)) {
          gl.uniform1iv(loc, value);
        } else if (typeof value === 'number') {
          if (isInt) gl.uniform1i(loc, value); else gl.uniform1f(loc, value);
        } else {
          const setter = `uniform${value.length}${isInt ? 'i' : 'f'}v`;
          gl[setter](loc, value);
        }
      }
      if (scatter) {
        gl.clearBufferiv(gl.COLOR, 0, scatter.clear);
        gl.drawArrays(gl.POINTS, 0, scatter.points);
      } else {
        gl.drawArrays(gl.TRIANGLES, 0, counted ? 6 : 3);
      }
    },
    dispose() {
      gl.deleteProgram(program);
    },
  };
}

/** The WebGL2 context with the capabilities the pipeline needs, or a clear CapabilityError. */
export function getContext(canvasOrGl, attributes = {}) {
  let gl = canvasOrGl;
  if (!(typeof WebGL2RenderingContext !== 'undefined' && gl instanceof WebGL2RenderingContext)) {
    if (!canvasOrGl || typeof canvasOrGl.getContext !== 'function') {
      throw new TypeError('createLineDetector: expected a canvas, an OffscreenCanvas or a ' +
        'WebGL2RenderingContext');
    }
    gl = canvasOrGl.getContext('webgl2', {
      antialias: false, depth: false, stencil: false, premultipliedAlpha: false,
      preserveDrawingBuffer: false, powerPreference: 'high-performance', ...attributes,
    });
    if (!gl) {
      throw new CapabilityError('WebGL2 is not available in this browser (canvas.getContext' +
        '("webgl2") returned null); use a current Chrome, Edge, Firefox or Safari 15+ with ' +
        'hardware acceleration enabled');
    }
  }
  if (!gl.getExtension('EXT_color_buffer_float')) {
    throw new CapabilityError('WebGL2 extension EXT_color_buffer_float is missing: this GPU ' +
      'cannot render to float textures, which the line segment map needs');
  }
  return gl;
}

/** Renderer strings, for logs and golden files. */
export function rendererInfo(gl) {
  const debug = gl.getExtension('WEBGL_debug_renderer_info');
  return {
    version: gl.getParameter(gl.VERSION),
    shadingLanguage: gl.getParameter(gl.SHADING_LANGUAGE_VERSION),
    vendor: gl.getParameter(gl.VENDOR),
    renderer: gl.getParameter(gl.RENDERER),
    unmaskedVendor: debug ? gl.getParameter(debug.UNMASKED_VENDOR_WEBGL) : null,
    unmaskedRenderer: debug ? gl.getParameter(debug.UNMASKED_RENDERER_WEBGL) : null,
    maxTextureSize: gl.getParameter(gl.MAX_TEXTURE_SIZE),
    maxDrawBuffers: gl.getParameter(gl.MAX_DRAW_BUFFERS),
  };
}

/** Reads a whole float target (or a sub-rectangle) synchronously. For tests and debug views. */
export function readTexture(gl, tex, x = 0, y = 0, width = tex.width, height = tex.height) {
  const fb = gl.createFramebuffer();
  gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
  gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, tex.texture, 0);
  const [, , type] = tex.spec;
  const integer = tex.spec[1].endsWith('_INTEGER');
  let out;
  if (type === 'FLOAT') {
    out = new Float32Array(width * height * 4);
    gl.readPixels(x, y, width, height, gl.RGBA, gl.FLOAT, out);
  } else if (integer && type === 'INT') {
    out = new Int32Array(width * height * 4);
    gl.readPixels(x, y, width, height, gl.RGBA_INTEGER, gl.INT, out);
  } else if (integer) {
    out = new Uint32Array(width * height * 4);
    gl.readPixels(x, y, width, height, gl.RGBA_INTEGER, gl.UNSIGNED_INT, out);
  } else {
    out = new Uint8Array(width * height * 4);
    gl.readPixels(x, y, width, height, gl.RGBA, gl.UNSIGNED_BYTE, out);
  }
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  gl.deleteFramebuffer(fb);
  return out;
}
