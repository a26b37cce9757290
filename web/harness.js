// The page the Python harness drives. It exposes `window.harnessPage`:
//   state: 'loading' | 'ready' | 'error', error: message when state is 'error';
//   info() → renderer strings; luminance(key, w, h) → base64 of the luma bytes;
//   detect(key, w, h, options, primitives) → {segments: base64 Float32Array, stride, count, ms,
//     timings}; with primitives = {kinds: ['quads', 'parallel', 'markers'], options,
//     markerOptions} also quads / parallel / markers (their typed arrays as base64);
//   detectAsync(key, w, h, options, primitives) → the same as detect, read back behind a fence;
//   stages(key, w, h, options, names) → base64 of intermediate textures (image space);
//   benchmark(key, w, h, options, frames, profile, primitives, method) → [timings of each
//     run] (method 'detect' or 'detectAsync');
//   primitiveMaps(key, w, h, options, primitives) → the primitive stage's lookup maps.
// Images come in as raw RGBA bytes fetched from the harness's server (KEY below), results go
// out as base64 of typed arrays: arrays of numbers are slow through CDP.
import { readTexture, setStrict } from './lib/gl.js';
import { ContextLostError, DEFAULT_OPTIONS, createLineDetector } from './lib/linemaps.js';

// Tests run with the development checks: a pass given an input or uniform its shaders do not
// declare throws (gl.js setStrict).
setStrict(true);

const page = { state: 'loading', error: null };
window.harnessPage = page;

// After a GPU process dies, read-backs return zeros: one pixel cleared to a known colour and
// read back proves that the GPU still answers (a synchronous round trip, about a millisecond).
const probes = new WeakMap();
function gpuAnswers(gl) {
  let probe = probes.get(gl);
  if (!probe) {
    const texture = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, texture);
    gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA8, 1, 1);
    const framebuffer = gl.createFramebuffer();
    probe = { texture, framebuffer, pixel: new Uint8Array(4) };
    probes.set(gl, probe);
  }
  const previous = gl.getParameter(gl.FRAMEBUFFER_BINDING);
  const clear = gl.getParameter(gl.COLOR_CLEAR_VALUE);
  gl.bindFramebuffer(gl.FRAMEBUFFER, probe.framebuffer);
  gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, probe.texture, 0);
  gl.clearColor(0, 1, 0, 1);
  gl.clear(gl.COLOR_BUFFER_BIT);
  probe.pixel.fill(0);
  gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, probe.pixel);
  gl.bindFramebuffer(gl.FRAMEBUFFER, previous);
  gl.clearColor(clear[0], clear[1], clear[2], clear[3]);
  return probe.pixel[1] === 255 && probe.pixel[3] === 255;
}

/**
 * `fn` with the context checked before and after it. The library throws ContextLostError when
 * it sees the loss; this also catches a GPU process that died mid-call, whose read-backs
 * return zeros before the page is told (the loss arrives as a task of its own).
 */
function guarded(method, getDetector, fn) {
  return async (...args) => {
    const gl = getDetector().gl;
    const lost = () => new ContextLostError(`${method}: the WebGL context is lost (GPU process ` +
      'crash, driver reset or WEBGL_lose_context); its results would be empty');
    if (gl.isContextLost()) throw lost();
    let result;
    try {
      result = await fn(...args);
    } catch (error) {
      if (gl.isContextLost()) throw lost();
      throw error;
    }
    await new Promise((resolve) => { setTimeout(resolve, 0); }); // let a loss be told
    if (gl.isContextLost() || !gpuAnswers(gl)) throw lost();
    return result;
  };
}

// Image bytes are served by the harness's own server under /_harness/blob/KEY (one use each).
async function fetchBytes(key) {
  const response = await fetch(`/_harness/blob/${encodeURIComponent(key)}`);
  if (!response.ok) throw new Error(`image bytes ${key}: HTTP ${response.status}`);
  return new Uint8Array(await response.arrayBuffer());
}

/** The primitive lists of a detect() result, typed arrays as base64 (undefined when none). */
function primitivesOut(result) {
  const out = {};
  for (const kind of ['quads', 'parallel', 'markers']) {
    if (!result[kind]) continue;
    out[kind] = Object.fromEntries(Object.entries(result[kind]).map(([k, v]) =>
      [k, ArrayBuffer.isView(v) ? toBase64(v) : v]));
  }
  return out;
}

function primitiveArgs(primitives) {
  return primitives ? { primitives: primitives.kinds, primitiveOptions: primitives.options || {},
    markerOptions: primitives.markerOptions || {} } : {};
}

function toBase64(view) {
  const bytes = new Uint8Array(view.buffer, view.byteOffset, view.byteLength);
  let binary = '';
  const chunk = 0x8000;
  for (let i = 0; i < bytes.length; i += chunk) {
    binary += String.fromCharCode.apply(null, bytes.subarray(i, i + chunk));
  }
  return btoa(binary);
}

async function start() {
  const canvas = document.getElementById('gl');
  let detector = await createLineDetector(canvas);
  let currentOptions = JSON.stringify({});

  // Each call's options are taken over the defaults, not over the previous call's, as in the
  // CLI and the NumPy reference: the one place where they meet the schema's defaults.
  function withOptions(options) {
    const key = JSON.stringify(options || {});
    if (key !== currentOptions) {
      detector.setOptions(options || {}, DEFAULT_OPTIONS);
      currentOptions = key;
    }
    return detector;
  }

  page.info = () => ({ ...detector.info(), userAgent: navigator.userAgent });
  page.luminance = async (key, width, height) => {
    const data = await fetchBytes(key);
    return toBase64(detector.luminance({ data, width, height }));
  };
  page.detect = async (key, width, height, options, primitives) => {
    const data = await fetchBytes(key);
    const result = withOptions(options).detect({ data, width, height }, primitiveArgs(primitives));
    return {
      segments: toBase64(result.segments),
      stride: result.stride,
      fields: result.fields,
      count: result.count,
      width: result.width,
      height: result.height,
      atoms: result.atoms,
      kernel: result.kernel,
      threshold: result.threshold,
      ms: result.timings.upload + result.timings.pipeline, // upload to the 1-pixel sync
      timings: result.timings,
      ...primitivesOut(result),
    };
  };
  page.detectAsync = async (key, width, height, options, primitives) => {
    const data = await fetchBytes(key);
    const result = await withOptions(options).detectAsync({ data, width, height },
      primitiveArgs(primitives));
    return {
      segments: toBase64(result.segments), stride: result.stride, fields: result.fields,
      count: result.count, width: result.width, height: result.height,
      truncated: result.truncated, atoms: result.atoms, kernel: result.kernel,
      threshold: result.threshold, ms: result.timings.total,
      timings: result.timings, ...primitivesOut(result),
    };
  };
  // Intermediate textures of the pipeline, for stage-by-stage comparison with the reference.
  page.stages = async (key, width, height, options, names) => {
    const data = await fetchBytes(key);
    const det = withOptions(options);
    const result = det.detect({ data, width, height });
    const out = { segments: toBase64(result.segments), count: result.count, stride: result.stride };
    for (const name of names) out[name] = toBase64(det.readStage(name));
    return out;
  };
  // The primitive stage's lookup maps (start map: 4 channels, coverage map: channel 0) of one
  // frame, for comparison with harness/primitives.py; the segments they were drawn from too.
  page.primitiveMaps = async (key, width, height, options, primitives) => {
    const data = await fetchBytes(key);
    const det = withOptions(options);
    const result = det.detect({ data, width, height }, primitiveArgs(primitives));
    const tex = det.primitiveTextures;
    return { segments: toBase64(result.segments), count: result.count, stride: result.stride,
      starts: toBase64(readTexture(det.gl, tex.starts)),
      cover: toBase64(readTexture(det.gl, tex.cover)) };
  };
  // Speed: the same frame `frames` times; returns the timings of each run (profile: per pass).
  page.benchmark = async (key, width, height, options, frames, profile, primitives,
    method = 'detect') => {
    const data = await fetchBytes(key);
    const det = withOptions(options);
    const runs = [];
    for (let i = 0; i < frames; i++) {
      if (method === 'detectAsync') { // one frame at a time: queue, fence, read back
        runs.push((await det.detectAsync({ data, width, height }, primitiveArgs(primitives)))
          .timings);
      } else {
        runs.push(det.detect({ data, width, height },
          { profile: !!profile, ...primitiveArgs(primitives) }).timings);
      }
    }
    return runs;
  };
  for (const method of ['luminance', 'detect', 'detectAsync', 'stages', 'primitiveMaps',
    'benchmark']) {
    page[method] = guarded(method, () => detector, page[method]);
  }
  page.recreate = async (options) => {
    detector.dispose();
    detector = await createLineDetector(canvas, options || {});
    currentOptions = JSON.stringify(options || {});
  };
  // Warm up: SwiftShader compiles each pipeline on its first draw, which is not frame time.
  detector.detect({ data: new Uint8Array(64 * 64 * 4).map((_, i) => (i * 37) % 251), width: 64,
    height: 64 });
  page.state = 'ready';
}

start().catch((error) => {
  page.state = 'error';
  page.error = String(error && error.message ? error.message : error);
  console.error(error);
});
