// The page the Python harness drives. It exposes `window.harnessPage`:
//   state: 'loading' | 'ready' | 'error', error: message when state is 'error';
//   info() → renderer strings; luminance(b64, w, h) → base64 of the luma bytes;
//   detect(b64, w, h, options) → {segments: base64 Float32Array, stride, count, ms, timings}.
// Images travel as base64 of raw RGBA bytes both ways: arrays of numbers are slow through CDP.
import { createLineDetector } from './lib/linemaps.js';

const page = { state: 'loading', error: null };
window.harnessPage = page;

function fromBase64(b64) {
  const binary = atob(b64);
  const bytes = new Uint8Array(binary.length);
  for (let i = 0; i < binary.length; i++) bytes[i] = binary.charCodeAt(i);
  return bytes;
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

  function withOptions(options) {
    const key = JSON.stringify(options || {});
    if (key !== currentOptions) {
      detector.setOptions(options || {});
      currentOptions = key;
    }
    return detector;
  }

  page.info = () => ({ ...detector.info(), userAgent: navigator.userAgent });
  page.luminance = (b64, width, height) => {
    const data = fromBase64(b64);
    return toBase64(detector.luminance({ data, width, height }));
  };
  page.detect = (b64, width, height, options) => {
    const data = fromBase64(b64);
    const result = withOptions(options).detect({ data, width, height });
    return {
      segments: toBase64(result.segments),
      stride: result.stride,
      fields: result.fields,
      count: result.count,
      width: result.width,
      height: result.height,
      ms: result.timings.total,
      timings: result.timings,
    };
  };
  // Intermediate textures of the pipeline, for stage-by-stage comparison with the reference.
  page.stages = (b64, width, height, options, names) => {
    const data = fromBase64(b64);
    const det = withOptions(options);
    const result = det.detect({ data, width, height });
    const out = { segments: toBase64(result.segments), count: result.count, stride: result.stride };
    for (const name of names) out[name] = toBase64(det.readStage(name));
    return out;
  };
  page.profile = (b64, width, height, options, repeats) => {
    const data = fromBase64(b64);
    const det = withOptions(options);
    const runs = [];
    for (let i = 0; i < repeats; i++) runs.push(det.detect({ data, width, height }, { profile: true }).timings);
    return runs;
  };
  page.recreate = async (options) => {
    detector.dispose();
    detector = await createLineDetector(canvas, options || {});
    currentOptions = JSON.stringify(options || {});
  };
  page.state = 'ready';
}

start().catch((error) => {
  page.state = 'error';
  page.error = String(error && error.message ? error.message : error);
  console.error(error);
});
