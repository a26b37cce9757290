// Line Segment Maps: fast, deterministic line segment detection on the GPU (WebGL2).
// After Gernot Ziegler, "Line Segment Maps: Fast and Deterministic Line Detection on the GPU",
// GTC 2016. This module is the library's entry point; it has no runtime dependencies.

import {
  createPass, createTarget, createTexture, deleteTarget, deleteTexture, fetchShaderSource,
  getContext, readTexture, rendererInfo,
} from './gl.js';
import { sourceSize, uploadSource } from './source.js';

export { CapabilityError, ShaderError } from './gl.js';

/** The columns of one segment record in `detect().segments`. */
export const SEGMENT_FIELDS = Object.freeze(['x1', 'y1', 'x2', 'y2']);

/** Default detector options, in one place. */
export const DEFAULT_OPTIONS = Object.freeze({});

/** Validated copy of `options` merged over the defaults; unknown keys throw, naming the key. */
export function validateOptions(options = {}) {
  if (options === null || typeof options !== 'object') {
    throw new TypeError(`options must be an object, got ${options === null ? 'null' : typeof options}`);
  }
  for (const key of Object.keys(options)) {
    if (!(key in DEFAULT_OPTIONS)) {
      throw new RangeError(`unknown option "${key}" (known: ${Object.keys(DEFAULT_OPTIONS).join(', ') || 'none'})`);
    }
  }
  return { ...DEFAULT_OPTIONS, ...options };
}

/** The passes, in the order of the talk. Each is one file in web/shaders/. */
const PASSES = [
  { name: 'luminance', file: 'luminance.frag', inputs: ['u_frame'] },
];

/**
 * Creates a detector on a canvas (or an existing WebGL2 context).
 * Resolves once every pass has compiled: shader errors surface here, not on the first frame.
 */
export async function createLineDetector(canvasOrGl, options = {}) {
  const gl = getContext(canvasOrGl);
  let opts = validateOptions(options);
  const bodies = await Promise.all(PASSES.map((pass) => fetchShaderSource(pass.file)));
  const passes = {};
  PASSES.forEach((pass, i) => {
    passes[pass.name] = createPass(gl, { ...pass, body: bodies[i] });
  });

  const maxTextureSize = gl.getParameter(gl.MAX_TEXTURE_SIZE);
  let size = null;
  let textures = {};
  let targets = {};

  // Allocate per size, never per frame.
  function resize(width, height) {
    if (size && size.width === width && size.height === height) return;
    if (width > maxTextureSize || height > maxTextureSize) {
      throw new RangeError(`image ${width}×${height} is larger than this GPU's ` +
        `MAX_TEXTURE_SIZE (${maxTextureSize}); downscale it first`);
    }
    releaseSized();
    textures = {
      frame: createTexture(gl, 'frame', width, height, 'rgba8'),
      luminance: createTexture(gl, 'luminance', width, height, 'r32f'),
    };
    targets = {
      luminance: createTarget(gl, 'luminance', [textures.luminance]),
    };
    size = { width, height };
  }

  function releaseSized() {
    Object.values(targets).forEach((t) => deleteTarget(gl, t));
    Object.values(textures).forEach((t) => deleteTexture(gl, t));
    targets = {};
    textures = {};
    size = null;
  }

  function upload(source) {
    const { width, height } = sourceSize(source);
    resize(width, height);
    uploadSource(gl, textures.frame, source);
    return { width, height };
  }

  function runLuminance() {
    passes.luminance.run(targets.luminance, { u_frame: textures.frame });
  }

  return {
    gl,
    get options() { return { ...opts }; },
    setOptions(next) { opts = validateOptions({ ...opts, ...next }); },
    /** Named GPU textures of the current frame (for debug views and the primitives stage). */
    get textures() { return { ...textures }; },
    info() { return rendererInfo(gl); },

    /** Runs the luminance pass and reads it back: Uint8Array, one byte per pixel, top row first. */
    luminance(source) {
      const { width, height } = upload(source);
      runLuminance();
      const rgba = readTexture(gl, textures.luminance);
      const out = new Uint8Array(width * height);
      for (let i = 0; i < out.length; i++) out[i] = rgba[i * 4];
      return out;
    },

    /**
     * The line list of one frame. Until the detector passes land this runs the luminance pass
     * only and returns no segments.
     */
    detect(source) {
      const t0 = performance.now();
      const { width, height } = upload(source);
      runLuminance();
      readTexture(gl, textures.luminance, 0, 0, 1, 1);
      const total = performance.now() - t0;
      return {
        segments: new Float32Array(0), stride: SEGMENT_FIELDS.length, fields: SEGMENT_FIELDS,
        count: 0, width, height, timings: { total },
      };
    },

    dispose() {
      releaseSized();
      Object.values(passes).forEach((pass) => pass.dispose());
    },
  };
}
