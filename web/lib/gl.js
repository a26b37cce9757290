// WebGL2 plumbing for the Line Segment Maps pipeline: shader loading with readable errors,
// named textures and framebuffers, and "a pass is a value" (one fragment shader, named inputs,
// named outputs, run with per-call uniforms).

import {
  declaredUniforms, describeCompileError, loadShaderFiles, resolveIncludes, shaderHeader,
  ShaderError,
} from './shaders.js';

export {
  describeCompileError, resolveIncludes, shaderHeader, shaderIncludes, ShaderError,
} from './shaders.js';

// Development checks (see setStrict): off unless a page turns them on.
let strict = false;

/**
 * Turns the development checks of every pass on or off (returns the previous setting). On, a
 * texture or uniform that a pass is given but its shaders do not declare, or a uniform value
 * of the wrong shape, throws, naming the pass: a wiring mistake that WebGL would pass over in
 * silence. The test harness page and the demo turn them on. Off (the default, a library in a
 * page), such inputs are ignored: an input the program does not declare cannot change what it
 * computes, and the check would cost a loop over every pass's inputs each frame.
 */
export function setStrict(on = true) {
  const previous = strict;
  strict = Boolean(on);
  return previous;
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
const COUNTED_VERTEX = resolveIncludes('(counted vertex)', () => `uniform isampler2D u_countPyramid;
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
`);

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

/** Shader files live beside this module in ../shaders/ (paths under it, e.g. `common/x.glsl`). */
export function shaderUrl(file) {
  return new URL(`../shaders/${file}`, import.meta.url).href;
}

const sourceCache = new Map();

/**
 * Fetches shader `file` and, recursively, the files it includes, and resolves the includes
 * (shaders.js resolveIncludes): `{file, source, files}`. An include that is not there throws
 * a ShaderError naming it and the line that includes it.
 */
export async function fetchShader(file) {
  const texts = await loadShaderFiles(file, (name) => fetchShaderSource(name).catch((error) => {
    if (name !== file && error.status === 404) return undefined; // resolveIncludes names it
    throw error;
  }));
  return resolveIncludes(file, (name) => texts.get(name));
}

/** Fetches the text of a shader file (cached per URL). */
export async function fetchShaderSource(file) {
  const url = shaderUrl(file);
  if (!sourceCache.has(url)) {
    sourceCache.set(url, fetch(url).then(async (response) => {
      if (!response.ok) {
        throw new ShaderError(`cannot load shader ${file}: HTTP ${response.status}`,
          { file, url, status: response.status });
      }
      return response.text();
    }).catch((error) => {
      sourceCache.delete(url);
      throw error;
    }));
  }
  return sourceCache.get(url);
}

function compileShader(gl, type, source, passName, files) {
  const shader = gl.createShader(type);
  gl.shaderSource(shader, source);
  gl.compileShader(shader);
  if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) {
    const log = gl.getShaderInfoLog(shader) || '(no log)';
    gl.deleteShader(shader);
    if (gl.isContextLost()) {
      throw new ShaderError(`WebGL context lost while compiling pass "${passName}"`,
        { pass: passName, file: files[0].file });
    }
    const described = describeCompileError(passName, files, log);
    throw new ShaderError(described.message,
      { pass: passName, file: described.file, line: described.line, log });
  }
  return shader;
}

/**
 * Compiles and links one pass's program from resolved shaders (`{file, source, files}`, see
 * fetchShader), each given the header with `defines`. Fails at start-up, with the pass name
 * and the file and line. The vertex shader is the full-screen triangle unless `vertex` gives
 * one (point scatters, counted passes).
 */
export function createProgram(gl, passName, fragment, defines = {}, vertex = null) {
  const vertexShader = vertex
    ? compileShader(gl, gl.VERTEX_SHADER, shaderHeader(defines) + vertex.source, passName,
      vertex.files)
    : compileShader(gl, gl.VERTEX_SHADER, VERTEX_SOURCE, passName,
      [{ file: '(vertex)', body: VERTEX_SOURCE }]);
  const fragmentShader = compileShader(gl, gl.FRAGMENT_SHADER,
    shaderHeader(defines) + fragment.source, passName, fragment.files);
  const program = gl.createProgram();
  gl.attachShader(program, vertexShader);
  gl.attachShader(program, fragmentShader);
  gl.linkProgram(program);
  gl.deleteShader(vertexShader);
  gl.deleteShader(fragmentShader);
  if (!gl.getProgramParameter(program, gl.LINK_STATUS)) {
    const log = gl.getProgramInfoLog(program);
    gl.deleteProgram(program);
    throw new ShaderError(`shader link error in pass "${passName}" (${fragment.file}): ${log}`,
      { pass: passName, file: fragment.file, log });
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

/** Components of a uniform type, and whether it is set with integers (getActiveUniform's type). */
function uniformKind(gl, type) {
  const kinds = {
    [gl.FLOAT]: [1, 'f'], [gl.FLOAT_VEC2]: [2, 'f'], [gl.FLOAT_VEC3]: [3, 'f'],
    [gl.FLOAT_VEC4]: [4, 'f'],
    [gl.INT]: [1, 'i'], [gl.INT_VEC2]: [2, 'i'], [gl.INT_VEC3]: [3, 'i'], [gl.INT_VEC4]: [4, 'i'],
    [gl.BOOL]: [1, 'i'], [gl.BOOL_VEC2]: [2, 'i'], [gl.BOOL_VEC3]: [3, 'i'],
    [gl.BOOL_VEC4]: [4, 'i'],
    [gl.UNSIGNED_INT]: [1, 'ui'], [gl.UNSIGNED_INT_VEC2]: [2, 'ui'],
    [gl.UNSIGNED_INT_VEC3]: [3, 'ui'], [gl.UNSIGNED_INT_VEC4]: [4, 'ui'],
  };
  return kinds[type] || null;
}

/** Whether a getActiveUniform type is a sampler (a texture input). */
function isSampler(gl, type) {
  return [gl.SAMPLER_2D, gl.INT_SAMPLER_2D, gl.UNSIGNED_INT_SAMPLER_2D, gl.SAMPLER_3D,
    gl.SAMPLER_2D_ARRAY, gl.INT_SAMPLER_2D_ARRAY, gl.UNSIGNED_INT_SAMPLER_2D_ARRAY,
    gl.SAMPLER_CUBE, gl.SAMPLER_2D_SHADOW].includes(type);
}

/**
 * The active uniforms of a linked program, from its own reflection: `samplers` (names, in
 * texture-unit order) and `uniforms` (name → {location, set(value)}, the setter chosen by
 * the declared type: float, int, bool, uint, their vectors and arrays). Locations are looked
 * up once, here.
 */
function reflectUniforms(gl, program) {
  const samplers = [];
  const uniforms = new Map();
  const count = gl.getProgramParameter(program, gl.ACTIVE_UNIFORMS);
  for (let i = 0; i < count; i++) {
    const info = gl.getActiveUniform(program, i);
    const name = info.name.replace(/\[0\]$/, '');
    const location = gl.getUniformLocation(program, info.name);
    if (isSampler(gl, info.type)) {
      samplers.push({ name, location });
      continue;
    }
    const kind = uniformKind(gl, info.type);
    if (!kind) continue; // a matrix: no pass has one
    const [components, suffix] = kind;
    const vector = `uniform${components}${suffix}v`;
    const scalar = `uniform1${suffix}`;
    const array = info.size > 1 || components > 1;
    uniforms.set(name, {
      location, components, length: components * info.size, array,
      set: array ? (value) => gl[vector](location, value) : (value) => gl[scalar](location, value),
    });
  }
  return { samplers, uniforms };
}

/**
 * A pass: one fragment program with named sampler inputs. `run(target, inputs, uniforms)` draws
 * a full-screen triangle into `target`. The program's own reflection says which textures it
 * reads (its active samplers: each must be given, by name, in `inputs`) and how each uniform
 * is set (its declared type: a number for a scalar, an array for a vector or an array). With
 * setStrict(true), an input or uniform the shaders do not declare throws. With a `vertex`
 * shader (resolved, as `fetchShader` returns it), `run(…, {points, clear})` instead clears the
 * target's first buffer to `clear` (an Int32Array) and draws `points` gl.POINTS (a scatter:
 * the vertex shader places each point by gl_VertexID). A `counted` pass draws only the rows
 * of its target that hold the first elements of a list, as counted on the GPU: its target must
 * carry `count` = {pyramid (a HistoPyramid texture), top (its top texel: {x, y, lod}, see
 * histopyramid.js), cap, rowWidth, rowsPer} (rows drawn: ⌈min(count, cap) / rowWidth⌉ ·
 * rowsPer, at most the target's height).
 */
export function createPass(gl, {
  name, file, source, files, defines = {}, vertex = null, counted = false,
}) {
  const fragment = { file, source, files };
  const vertexShader = counted ? COUNTED_VERTEX : vertex;
  const program = createProgram(gl, name, fragment, defines, vertexShader);
  const reflected = reflectUniforms(gl, program);
  const { uniforms } = reflected;
  // The counted vertex shader's pyramid is bound by `run` itself, after the inputs.
  const samplers = reflected.samplers.filter((s) => s.name !== 'u_countPyramid');
  const countSampler = reflected.samplers.find((s) => s.name === 'u_countPyramid');
  // What the sources declare, active or not (the compiler drops what a program does not use):
  // the development checks accept those.
  const declared = declaredUniforms(fragment.source +
    (vertexShader ? `\n${vertexShader.source}` : ''));
  const shaderFiles = vertexShader ? `${file}, ${vertexShader.file}` : file;
  // Sampler i reads texture unit i, set once: a sampler uniform set on every draw makes the
  // driver rebind the program's textures each time. (The caller's program is restored: the
  // context may be the page's own.)
  const callerProgram = gl.getParameter(gl.CURRENT_PROGRAM);
  gl.useProgram(program);
  samplers.forEach((sampler, unit) => gl.uniform1i(sampler.location, unit));
  if (countSampler) gl.uniform1i(countSampler.location, samplers.length);
  gl.useProgram(callerProgram);
  const lastValues = new Map();
  const samplerNames = new Set(samplers.map((s) => s.name));

  /** The development checks of one run's inputs and uniforms (setStrict). */
  function check(textures, values) {
    for (const input of Object.keys(textures)) {
      if (!samplerNames.has(input) && !/sampler/i.test(declared.get(input))) {
        throw new Error(`pass "${name}": input "${input}" is not a sampler of ${shaderFiles}`);
      }
    }
    for (const [uniform, value] of Object.entries(values)) {
      const type = declared.get(uniform);
      if (type === undefined || /sampler/i.test(type)) {
        throw new Error(`pass "${name}": uniform "${uniform}" is not declared in ${shaderFiles}`);
      }
      const active = uniforms.get(uniform);
      if (!active) continue; // declared, but the program does not use it
      const shape = typeof value === 'number' ? 'number' : `${value.length} values`;
      if (active.array ? typeof value === 'number' || value.length !== active.length
        : typeof value !== 'number') {
        throw new Error(`pass "${name}": uniform "${uniform}" (${type}) was given ${shape}`);
      }
    }
  }

  return {
    name,
    file,
    program,
    run(target, textures = {}, values = {}, scatter = null) {
      if (strict) check(textures, values);
      gl.useProgram(program);
      gl.bindFramebuffer(gl.FRAMEBUFFER, target ? target.framebuffer : null);
      const width = target ? target.width : gl.drawingBufferWidth;
      const height = target ? target.height : gl.drawingBufferHeight;
      // A target may be a rectangle of its framebuffer (x, y: a HistoPyramid's atlas).
      gl.viewport(target && target.x ? target.x : 0, target && target.y ? target.y : 0, width,
        height);
      samplers.forEach((sampler, unit) => {
        const tex = textures[sampler.name];
        if (!tex) throw new Error(`pass "${name}": input "${sampler.name}" is missing`);
        gl.activeTexture(gl.TEXTURE0 + unit);
        gl.bindTexture(gl.TEXTURE_2D, tex.texture);
      });
      if (counted) {
        const c = target && target.count;
        if (!c) throw new Error(`pass "${name}": a counted pass needs target.count`);
        gl.activeTexture(gl.TEXTURE0 + samplers.length);
        gl.bindTexture(gl.TEXTURE_2D, c.pyramid.texture);
        values = { ...values, u_countTop: [c.top.x, c.top.y], u_countLevel: c.top.lod,
          u_countCap: c.cap,
          u_rowWidth: c.rowWidth, u_rowsPer: c.rowsPer, u_targetRows: height };
      }
      for (const [uniform, value] of Object.entries(values)) {
        const active = uniforms.get(uniform);
        if (!active) continue; // declared but unused, or (not strict) not declared
        // A uniform keeps its value in the program: set it only when it changes.
        const key = typeof value === 'number' ? value : Array.from(value).join();
        if (lastValues.get(uniform) === key) continue;
        lastValues.set(uniform, key);
        active.set(value);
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
