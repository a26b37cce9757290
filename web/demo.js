// The demo page: a camera, a video, an image or the bundled clip in; line segments, the
// pipeline's stages and timings out. The caller-side frame loop of the library's README:
// requestVideoFrameCallback (else requestAnimationFrame) → detectAsync, at most one frame in
// flight, frames skipped while the GPU is busy; nothing ever waits for a read-back.
//
// window.lineMapsDemo is the automation hook (see README, "The demo page"):
//   ready, options, setSource(kind, url?), lastResult, and a few extras for scripts.
import {
  cameraFromFov, CapabilityError, createLineDetector, DEFAULT_OPTIONS, MARKER_DICTIONARIES,
  OPTION_SCHEMA, SEGMENT_FIELDS, ShaderError, validateOptions,
} from './lib/linemaps.js';
import { drawMarkers } from './lib/draw-markers.js';
import { createStageViews, VIEWS } from './lib/views.js';
import { setStrict } from './lib/gl.js';

// The project's own page runs with the development checks (gl.js setStrict): a pass given an
// input or uniform its shaders do not declare throws here, and in the demo's tests.
setStrict(true);

// The clip in VP9 WebM, and in H.264 MP4 for browsers without WebM (older Safari on iOS).
const CLIP_URLS = {
  webm: new URL('assets/clip.webm', import.meta.url).href,
  mp4: new URL('assets/clip.mp4', import.meta.url).href,
};
function clipUrl() {
  const probe = document.createElement('video');
  return probe.canPlayType('video/webm; codecs="vp9"') ? CLIP_URLS.webm : CLIP_URLS.mp4;
}
const CLIP_FPS = 30;
const $ = (id) => document.getElementById(id);

/** One labelled control per detector option, from the schema (the library validates). */
const OPTION_UI = OPTION_SCHEMA.detector.options;
// quads / parallel / markers: 1 asks the detector for those primitives and draws them;
// dictionary: the markers' (the demo guesses the camera from a 60° field of view).
const VIEW_DEFAULTS = { view: 'frame', layer: 0, level: 1, quads: 0, parallel: 0, markers: 0,
  dictionary: '4X4_50' };
const DEMO_FOV = 60; // degrees across the frame: the pose's camera when none is known

/** An error whose message is meant for the person in front of the page. */
class DemoError extends Error {
  constructor(message, details = '') {
    super(message);
    this.name = 'DemoError';
    this.details = details;
  }
}

const app = {
  detector: null,
  views: null,
  renderer: '',
  maxTextureSize: 0,
  source: null, // {kind, label, element, isVideo, firstFrame, ...}
  sourceToken: 0,
  busy: false,
  pending: false,
  pendingOptions: null,
  lost: false,
  paused: false,
  profile: false,
  facing: 'environment',
  view: { ...VIEW_DEFAULTS },
  showSegments: true,
  options: { ...DEFAULT_OPTIONS },
  lastResult: null,
  frames: 0,
  frameTimes: [],
  frameMs: [], // milliseconds of the last frames, for the median in `stats`
};

// ---------------------------------------------------------------- messages

// What the alert on show is about: 'address' (bad settings in the URL, which stay bad until
// the address changes) or 'page' (anything else). A good source clears only the latter.
let alertAbout = null;

function showError(error, about = 'page') {
  alertAbout = about;
  const message = typeof error === 'string' ? error : error.message;
  $('alert-text').textContent = message;
  const details = $('alert-details');
  details.textContent = (error && error.details) || '';
  details.hidden = !details.textContent;
  $('alert').hidden = false;
}

function clearError() {
  alertAbout = null;
  $('alert').hidden = true;
  $('alert-text').textContent = '';
}

function say(message) {
  $('status').textContent = message;
}

/** Which of the browser features the detector needs are missing (for the no-WebGL2 message). */
function missingFeatures() {
  const missing = [];
  if (typeof WebGL2RenderingContext === 'undefined') {
    return ['WebGL2 (WebGL2RenderingContext is not defined)'];
  }
  const probe = document.createElement('canvas').getContext('webgl2');
  if (!probe) {
    missing.push('a WebGL2 context (canvas.getContext("webgl2") returned null: WebGL or ' +
      'hardware acceleration may be turned off)');
  } else {
    if (!probe.getExtension('EXT_color_buffer_float')) {
      missing.push('the EXT_color_buffer_float extension (rendering to float textures)');
    }
    const lose = probe.getExtension('WEBGL_lose_context');
    if (lose) lose.loseContext();
  }
  return missing;
}

function describeStartError(error) {
  if (error instanceof ShaderError) {
    return new DemoError(`A GPU program of the detector failed to build, so nothing can be ` +
      `detected in this browser (pass "${error.pass || '?'}"). Please report it with your ` +
      'browser and GPU.', error.message);
  }
  if (error instanceof CapabilityError || /WebGL/.test(error.message)) {
    const missing = missingFeatures();
    const list = missing.length ? ` Missing: ${missing.join('; ')}.` : '';
    return new DemoError(`This browser cannot run the detector: it needs WebGL2 with float ` +
      `render targets.${list} Use a current Chrome, Edge, Firefox or Safari (15 or newer) with ` +
      'hardware acceleration turned on.', error.message);
  }
  return new DemoError(`The detector could not start: ${error.message}`);
}

function cameraError(error) {
  const name = error && error.name;
  if (name === 'NotAllowedError' || name === 'SecurityError') {
    return new DemoError('Camera access was denied. To use your camera, allow it for this page ' +
      "in the browser's site settings (the icon in the address bar) and press Camera again.");
  }
  if (name === 'NotFoundError' || name === 'OverconstrainedError') {
    return new DemoError('No camera was found. Connect one (or check that the system lets the ' +
      'browser see it) and press Camera again.');
  }
  if (name === 'NotReadableError' || name === 'AbortError') {
    return new DemoError('The camera is in use by another application or tab, or the system ' +
      'blocked it. Close the other application and press Camera again.');
  }
  return new DemoError(`The camera could not be started: ${error && error.message}`);
}

// ---------------------------------------------------------------- the detector

async function startDetector() {
  const canvas = $('gl');
  app.detector = await createLineDetector(canvas, app.options);
  app.views = await createStageViews(app.detector);
  const info = app.detector.info();
  app.renderer = info.unmaskedRenderer || info.renderer;
  app.maxTextureSize = info.maxTextureSize;
  $('renderer').textContent = app.renderer;
  app.lost = false;
}

function lostError() {
  return new DemoError('The GPU context is lost: the source is kept and will be shown once the ' +
    'browser restores the context.');
}

function watchContext() {
  const canvas = $('gl');
  canvas.addEventListener('webglcontextlost', (event) => {
    event.preventDefault(); // lets the browser restore the context
    app.lost = true;
    app.detector = null;
    app.views = null;
    // A source waiting for its first frame would wait for as long as the GPU is away.
    if (app.source && app.source.rejectFirst) app.source.rejectFirst(lostError());
    showError('The GPU context was lost (the graphics driver was reset or the tab used too ' +
      'much GPU memory). Detection resumes as soon as the browser restores it.');
    say('Waiting for the GPU…');
  });
  canvas.addEventListener('webglcontextrestored', async () => {
    try {
      await startDetector();
      clearError();
      say('GPU restored.');
      processFrame();
    } catch (error) {
      showError(describeStartError(error));
    }
  });
}

// ---------------------------------------------------------------- the frame loop

/** Detection of the current frame; while one is in flight, the newest frame waits its turn. */
async function processFrame() {
  const src = app.source;
  if (!src || !app.detector || app.lost) return;
  // A looping or seeking video has no current frame for a moment; its next frame calls again.
  if (src.isVideo && src.element.readyState < 2) return;
  if (app.busy) {
    app.pending = true;
    return;
  }
  app.busy = true;
  app.pending = false;
  const detector = app.detector;
  try {
    if (app.pendingOptions) {
      const next = app.pendingOptions;
      app.pendingOptions = null;
      detector.setOptions(next);
    }
    const started = performance.now();
    const primitives = ['quads', 'parallel', 'markers'].filter((kind) => app.view[kind]);
    const request = primitives.length ? { primitives } : {};
    if (app.view.markers) request.markerOptions = markerOptionsFor(src);
    const result = app.profile
      ? detector.detect(src.element, { profile: true, ...request })
      : await detector.detectAsync(src.element, request);
    if (src !== app.source || detector !== app.detector) return; // the source changed meanwhile
    deliver(result, src, performance.now() - started);
  } catch (error) {
    if (app.lost || detector !== app.detector) return;
    const readable = /MAX_TEXTURE_SIZE|2\^24/.test(error.message)
      ? new DemoError(`This frame is too large for the GPU: ${error.message}.`)
      : new DemoError(`Detection failed: ${error.message}`);
    if (src.rejectFirst) src.rejectFirst(readable);
    showError(readable);
  } finally {
    app.busy = false;
    if (app.pending && app.source) processFrame();
  }
}

function deliver(result, src, ms) {
  const { stride, count } = result;
  const segments = [];
  for (let i = 0; i < count; i++) {
    segments.push(Array.from(result.segments.subarray(i * stride, (i + 1) * stride)));
  }
  app.frames += 1;
  app.lastResult = {
    segments, fields: [...SEGMENT_FIELDS], stride, count, width: result.width,
    height: result.height, timings: { ...result.timings }, truncated: !!result.truncated,
    kernel: result.kernel, threshold: result.threshold, source: src.kind, frame: app.frames,
  };
  if (result.quads) app.lastResult.quads = quadList(result.quads);
  if (result.parallel) app.lastResult.parallel = pairList(result.parallel);
  if (result.markers) {
    app.lastResult.markers = markerList(result.markers);
    app.lastMarkers = { markers: result.markers, ...app.lastMarkerOptions };
  } else {
    app.lastMarkers = null;
  }
  const now = performance.now();
  app.frameTimes.push(now);
  app.frameMs.push(ms);
  if (app.frameMs.length > 30) app.frameMs.shift();
  while (app.frameTimes.length > 1 && now - app.frameTimes[0] > 2000) app.frameTimes.shift();
  render();
  showStats(result, ms);
  if (src.resolveFirst) {
    // Said once per source (a live region that changed every frame would never stop talking).
    // A video's count changes from frame to frame (the first may not be decoded yet): the
    // segment count is on screen beside the timings instead.
    say(src.isVideo ? `${src.label}: ${result.width}×${result.height}, detecting every frame.`
      : `${src.label}: ${result.width}×${result.height}, ${result.count} segments.`);
    src.resolveFirst();
    src.resolveFirst = src.rejectFirst = null;
  }
}

/** The view of the last frame (straight from the GPU textures) and the segments over it. */
function render() {
  const result = app.lastResult;
  if (!result || !app.views) return;
  try {
    app.views.draw(app.view.view, app.view);
  } catch (error) {
    showError(new DemoError(`The view "${app.view.view}" cannot be drawn: ${error.message}`));
    app.view.view = 'frame';
    $('view').value = 'frame';
    app.views.draw('frame');
  }
  const overlay = $('overlay');
  if (overlay.width !== result.width) overlay.width = result.width;
  if (overlay.height !== result.height) overlay.height = result.height;
  drawSegments(overlay.getContext('2d'), result);
  drawPrimitives(overlay.getContext('2d'), result);
  if (app.lastMarkers) drawMarkers(overlay.getContext('2d'), app.lastMarkers.markers, app.lastMarkers);
  updateViewControls();
}

function drawSegments(ctx, result) {
  ctx.clearRect(0, 0, ctx.canvas.width, ctx.canvas.height);
  if (!app.showSegments) return;
  const width = Math.max(1.5, result.width / 400);
  ctx.lineCap = 'round';
  // A dark edge under every stroke keeps the colours readable on bright frames.
  for (const pass of ['under', 'colour']) {
    ctx.lineWidth = pass === 'under' ? width + 2 : width;
    for (const s of result.segments) {
      const [x1, y1, x2, y2, , angle] = s;
      ctx.strokeStyle = pass === 'under' ? 'rgb(0 0 0 / 60%)' : `hsl(${angle} 100% 55%)`;
      ctx.beginPath();
      // The detector puts pixel centres at integers; a canvas puts them at +0.5.
      ctx.moveTo(x1 + 0.5, y1 + 0.5);
      ctx.lineTo(x2 + 0.5, y2 + 0.5);
      ctx.stroke();
    }
  }
}

/** Quadrilaterals as plain records: corners clockwise from the top-left-most, in pixels. */
function quadList(quads) {
  const out = [];
  for (let q = 0; q < quads.count; q++) {
    const c = quads.corners;
    out.push({
      corners: [0, 1, 2, 3].map((k) => [c[q * 8 + k * 2], c[q * 8 + k * 2 + 1]]),
      score: quads.score[q], segments: Array.from(quads.segments.subarray(q * 4, q * 4 + 4)),
    });
  }
  return out;
}

/** The marker options of a frame of `src`: the picked dictionary, a camera from DEMO_FOV. */
function markerOptionsFor(src) {
  const el = src.element;
  const width = el.videoWidth || el.naturalWidth || el.width;
  const height = el.videoHeight || el.naturalHeight || el.height;
  app.lastMarkerOptions = { dictionary: app.view.dictionary, size: 1,
    camera: cameraFromFov(width, height, DEMO_FOV) };
  return app.lastMarkerOptions;
}

/** Markers as plain records: id, corners from the marker's own top-left, pose when known. */
function markerList(markers) {
  const out = [];
  for (let k = 0; k < markers.count; k++) {
    const c = markers.corners;
    const record = { id: markers.ids[k], hamming: markers.hamming[k],
      corners: [0, 1, 2, 3].map((i) => [c[k * 8 + i * 2], c[k * 8 + i * 2 + 1]]) };
    if (markers.rotation) {
      record.rotation = Array.from(markers.rotation.subarray(k * 9, k * 9 + 9));
      record.translation = Array.from(markers.translation.subarray(k * 3, k * 3 + 3));
      record.reprojection = markers.reprojection[k];
    }
    out.push(record);
  }
  return out;
}

/** Parallel pairs as plain records: the two segments' indices, distance and overlap. */
function pairList(pairs) {
  const out = [];
  for (let k = 0; k < pairs.count; k++) {
    out.push({
      segments: [pairs.segments[k * 2], pairs.segments[k * 2 + 1]],
      distance: pairs.distance[k], overlap: pairs.overlap[k], opposite: !!pairs.opposite[k],
    });
  }
  return out;
}

function drawPrimitives(ctx, result) {
  const width = Math.max(2, result.width / 300);
  ctx.lineJoin = 'round';
  if (result.parallel) {
    ctx.strokeStyle = 'rgb(255 230 0)';
    ctx.lineWidth = width;
    for (const pair of result.parallel) {
      // The two lines and a rung between their midpoints.
      const [a, b] = pair.segments.map((i) => result.segments[i]);
      ctx.beginPath();
      ctx.moveTo((a[0] + a[2]) / 2 + 0.5, (a[1] + a[3]) / 2 + 0.5);
      ctx.lineTo((b[0] + b[2]) / 2 + 0.5, (b[1] + b[3]) / 2 + 0.5);
      for (const s of [a, b]) {
        ctx.moveTo(s[0] + 0.5, s[1] + 0.5);
        ctx.lineTo(s[2] + 0.5, s[3] + 0.5);
      }
      ctx.stroke();
    }
  }
  if (result.quads) {
    for (const pass of ['under', 'colour']) {
      ctx.strokeStyle = pass === 'under' ? 'rgb(0 0 0 / 70%)' : 'rgb(0 255 90)';
      ctx.lineWidth = pass === 'under' ? width + 3 : width + 1;
      for (const quad of result.quads) {
        ctx.beginPath();
        quad.corners.forEach(([x, y], k) => (k ? ctx.lineTo(x + 0.5, y + 0.5)
          : ctx.moveTo(x + 0.5, y + 0.5)));
        ctx.closePath();
        ctx.stroke();
      }
    }
  }
}

function median(values) {
  if (!values.length) return 0;
  const sorted = [...values].sort((a, b) => a - b);
  return sorted[sorted.length >> 1];
}

function showStats(result, ms) {
  const times = app.frameTimes;
  const fps = times.length > 1 ? (times.length - 1) / ((times.at(-1) - times[0]) / 1000) : 0;
  app.fps = fps;
  $('stat-fps').textContent = times.length > 1 ? fps.toFixed(1) : '–';
  $('stat-size').textContent = `${result.width}×${result.height}`;
  $('stat-kernel').textContent = `${result.kernel}×${result.kernel}, threshold ${result.threshold}`;
  const found = [result.quads ? `${result.quads.count} quads` : '',
    result.parallel ? `${result.parallel.count} pairs` : '',
    result.markers ? `${result.markers.count} markers` : ''].filter(Boolean).join(', ');
  $('stat-count').textContent = `${result.count}${result.truncated ? ' (node list grew)' : ''}` +
    (found ? `; ${found}` : '');
  const t = result.timings;
  $('stat-ms').textContent = app.profile
    ? `${(t.pipeline + t.upload).toFixed(1)} (profiled)`
    : `${ms.toFixed(1)} (queue ${t.queue.toFixed(1)})`;
  const details = $('profile-details');
  details.hidden = !app.profile;
  if (app.profile) {
    const skip = new Set(['upload', 'pipeline', 'readback', 'total']);
    const rows = Object.entries(t).filter(([k]) => !skip.has(k));
    rows.push(['upload', t.upload], ['read-back', t.readback], ['total', t.total]);
    $('profile-table').tBodies[0].replaceChildren(...rows.map(([name, value]) => {
      const tr = document.createElement('tr');
      const th = document.createElement('td');
      const td = document.createElement('td');
      th.textContent = name;
      td.textContent = value.toFixed(2);
      tr.append(th, td);
      return tr;
    }));
  }
}

/** Runs the loop of a video source: one detection per presented frame, skipped while busy. */
function startVideoLoop(src) {
  const video = src.element;
  if (typeof video.requestVideoFrameCallback === 'function') {
    const onFrame = () => {
      if (app.source !== src) return;
      src.handle = video.requestVideoFrameCallback(onFrame);
      processFrame();
    };
    src.handle = video.requestVideoFrameCallback(onFrame);
    src.cancelLoop = () => video.cancelVideoFrameCallback(src.handle);
  } else {
    let lastTime = -1;
    const onFrame = () => {
      if (app.source !== src) return;
      src.handle = requestAnimationFrame(onFrame);
      if (video.currentTime !== lastTime && !app.busy) {
        lastTime = video.currentTime;
        processFrame();
      }
    };
    src.handle = requestAnimationFrame(onFrame);
    src.cancelLoop = () => cancelAnimationFrame(src.handle);
  }
  video.addEventListener('seeked', () => processFrame());
}

// ---------------------------------------------------------------- sources

function waitForVideo(video, label) {
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => {
      cleanup();
      reject(new DemoError(`${label} did not deliver a frame within 20 s.`));
    }, 20000);
    const ok = () => {
      if (video.readyState >= 2 && video.videoWidth > 0) {
        cleanup();
        resolve();
      }
    };
    const fail = () => {
      cleanup();
      const code = video.error ? video.error.code : 0;
      reject(new DemoError(code === 4 || code === 3
        ? `${label} cannot be played: this browser cannot decode its format. Try a WebM ` +
          '(VP8, VP9, AV1) or an MP4 (H.264) video.'
        : `${label} could not be loaded${video.error && video.error.message
          ? ` (${video.error.message})` : ''}.`));
    };
    const cleanup = () => {
      clearTimeout(timer);
      video.removeEventListener('loadeddata', ok);
      video.removeEventListener('canplay', ok);
      video.removeEventListener('error', fail);
    };
    video.addEventListener('loadeddata', ok);
    video.addEventListener('canplay', ok);
    video.addEventListener('error', fail);
    ok();
  });
}

/**
 * Once it plays, the <video> is taken off the page (class "unseen": display: none); the canvas
 * shows the frame that was detected. A video on the page costs WebKitGTK a GL conversion and a
 * composite of every decoded frame, on the same software rasteriser as the detector (about a
 * third of a core for the clip: docs/BENCHMARKS.md, "WebKit"). A browser that pauses a video
 * nobody can see (iOS Safari does so for muted video that plays without a tap) gets it back
 * under the canvases, where it was, and playing. A camera stays on the page: a browser may stop
 * a hidden camera's frames without pausing it (iOS Safari is reported to).
 */
function playUnseen(src) {
  const video = src.element;
  video.classList.add('unseen');
  video.addEventListener('pause', () => {
    if (app.source !== src || app.paused || !video.classList.contains('unseen')) return;
    video.classList.remove('unseen');
    video.play().catch(() => {});
  });
}

function makeVideo() {
  const video = document.createElement('video');
  video.muted = true;
  video.playsInline = true;
  video.setAttribute('playsinline', '');
  video.setAttribute('aria-hidden', 'true');
  video.crossOrigin = 'anonymous';
  return video;
}

async function openVideo(kind, url, label) {
  const video = makeVideo();
  video.loop = true;
  video.src = url;
  $('stage').prepend(video);
  try {
    await waitForVideo(video, label);
    checkSize(video.videoWidth, video.videoHeight, label);
  } catch (error) {
    video.removeAttribute('src');
    video.remove();
    throw error;
  }
  return { kind, label, element: video, isVideo: true, url };
}

async function listCameras() {
  if (!navigator.mediaDevices || !navigator.mediaDevices.enumerateDevices) return [];
  const devices = await navigator.mediaDevices.enumerateDevices();
  return devices.filter((d) => d.kind === 'videoinput');
}

async function openCamera(deviceId) {
  if (!navigator.mediaDevices || !navigator.mediaDevices.getUserMedia) {
    throw new DemoError(window.isSecureContext
      ? 'This browser has no camera interface (navigator.mediaDevices.getUserMedia).'
      : 'The camera only works on a secure page: open the demo over https:// or on ' +
        'http://localhost (see README, "Phones").');
  }
  const video = {
    width: { ideal: 1280 }, height: { ideal: 720 },
    ...(deviceId ? { deviceId: { exact: deviceId } } : { facingMode: { ideal: app.facing } }),
  };
  let stream;
  try {
    stream = await navigator.mediaDevices.getUserMedia({ video, audio: false });
  } catch (error) {
    throw cameraError(error);
  }
  const element = makeVideo();
  element.srcObject = stream;
  $('stage').prepend(element);
  try {
    await waitForVideo(element, 'The camera');
  } catch (error) {
    stream.getTracks().forEach((t) => t.stop());
    element.remove();
    throw error;
  }
  const track = stream.getVideoTracks()[0];
  const settings = track && track.getSettings ? track.getSettings() : {};
  return {
    kind: 'webcam', label: track ? `Camera: ${track.label || 'camera'}` : 'Camera', element,
    isVideo: true, stream, deviceId: settings.deviceId || deviceId || '',
  };
}

/** Frames beyond the GPU's texture size (or the detector's 2^24 pixels) are refused, said why. */
function checkSize(w, h, label) {
  const max = app.maxTextureSize;
  if (max && (w > max || h > max)) {
    throw new DemoError(`${label} is ${w}×${h} pixels: larger than this GPU allows ` +
      `(at most ${max} pixels per side, its MAX_TEXTURE_SIZE). Scale it down and open it again.`);
  }
  if (w * h > 2 ** 24) {
    throw new DemoError(`${label} is ${w}×${h} pixels: more than the detector's 16.7 million ` +
      'pixels. Scale it down and open it again.');
  }
}

async function openImage(url, label) {
  const image = new Image();
  image.crossOrigin = 'anonymous';
  image.src = url;
  try {
    await image.decode();
  } catch {
    throw new DemoError(`${label} could not be decoded as an image. Try a PNG, JPEG, WebP or ` +
      'GIF file.');
  }
  checkSize(image.naturalWidth, image.naturalHeight, label);
  return { kind: 'image', label, element: image, isVideo: false, url };
}

function openSource(kind, url, label) {
  if (kind === 'clip') return openVideo('clip', clipUrl(), 'The demo clip');
  if (kind === 'webcam') return openCamera(url);
  if (kind === 'video' || kind === 'image') {
    if (!url) return Promise.reject(new DemoError(`setSource("${kind}") needs a URL`));
    const name = label ? `“${label}”` : `The ${kind}`;
    return kind === 'video' ? openVideo('video', url, name) : openImage(url, name);
  }
  return Promise.reject(new DemoError(`unknown source "${kind}" (use webcam, clip, video or ` +
    'image)'));
}

function stopSource(src) {
  if (!src) return;
  if (src.cancelLoop) src.cancelLoop();
  if (src.rejectFirst) src.rejectFirst(new DemoError('another source was chosen'));
  if (src.stream) src.stream.getTracks().forEach((t) => t.stop());
  if (src.isVideo) {
    src.element.pause();
    src.element.removeAttribute('src');
    src.element.srcObject = null;
    src.element.remove();
  }
  if (src.revoke) URL.revokeObjectURL(src.url);
}

/**
 * Switches to a source; resolves once its first frame has been processed. A camera that
 * cannot start (denied, absent, in use) falls back to the demo clip, with the reason shown.
 */
async function setSource(kind, url, label, { fallback = false } = {}) {
  const token = ++app.sourceToken;
  let src;
  try {
    src = await openSource(kind, url, label);
  } catch (error) {
    if (token === app.sourceToken) {
      showError(error);
      if (kind === 'webcam') {
        say('Camera unavailable: showing the demo clip.');
        if (!app.source || app.source.kind !== 'clip') {
          await setSource('clip', undefined, undefined, { fallback: true }).catch(() => {});
        }
      }
    }
    throw error;
  }
  if (token !== app.sourceToken) {
    stopSource(src);
    throw new DemoError('another source was chosen meanwhile');
  }
  const previous = app.source;
  src.firstFrame = new Promise((resolve, reject) => {
    src.resolveFirst = resolve;
    src.rejectFirst = reject;
  });
  src.firstFrame.catch(() => {});
  app.source = src;
  stopSource(previous);
  app.frameTimes = [];
  app.paused = false;
  if (src.isVideo) {
    await src.element.play().then(() => src.kind !== 'webcam' && playUnseen(src), () => {
      app.paused = true; // autoplay refused: the first frame is still shown, Play starts it
    });
    startVideoLoop(src);
  }
  updateSourceControls();
  if (src.kind === 'webcam') refreshCameraPicker(src).catch(() => {});
  processFrame();
  if (app.lost && src.rejectFirst) src.rejectFirst(lostError()); // no frame until restored
  await src.firstFrame;
  // A good source: an alert about an earlier one is stale now (a fallback keeps the reason).
  // The address's own alert stays: the source did not make it stale.
  if (!fallback && token === app.sourceToken && alertAbout !== 'address') clearError();
  return src.kind;
}

/** A file from the picker or a drop: an image or a video, anything else is said so. */
function openFile(file) {
  const type = file.type || '';
  const ext = (file.name.split('.').pop() || '').toLowerCase();
  let kind = null;
  if (type.startsWith('image/') || (!type && /^(png|jpe?g|gif|webp|avif|bmp)$/.test(ext))) {
    kind = 'image';
  } else if (type.startsWith('video/') || (!type && /^(webm|mp4|mov|m4v|ogv|mkv)$/.test(ext))) {
    kind = 'video';
  }
  if (!kind) {
    const error = new DemoError(`“${file.name}” is not an image or a video ` +
      `(its type is ${type || 'unknown'}). Open a PNG, JPEG, WebP or GIF image, or a WebM or ` +
      'MP4 video.');
    showError(error);
    return Promise.reject(error);
  }
  clearError();
  const url = URL.createObjectURL(file);
  return setSource(kind, url, file.name).then((result) => {
    if (app.source && app.source.url === url) app.source.revoke = true;
    return result;
  }, (error) => {
    URL.revokeObjectURL(url);
    throw error;
  });
}

async function refreshCameraPicker(src) {
  const cameras = await listCameras();
  const select = $('camera-select');
  select.replaceChildren(...cameras.map((camera, i) => {
    const option = document.createElement('option');
    option.value = camera.deviceId;
    option.textContent = camera.label || `Camera ${i + 1}`;
    return option;
  }));
  if (src.deviceId) select.value = src.deviceId;
  $('camera-row').hidden = cameras.length < 2;
  $('facing-row').hidden = cameras.length < 2;
}

// ---------------------------------------------------------------- settings in the URL hash

/** Options and view settings from a hash; bad values are reported and left at their defaults. */
function parseHash(hash) {
  const params = new URLSearchParams(hash.replace(/^#/, ''));
  const options = {};
  const view = { ...VIEW_DEFAULTS };
  const problems = [];
  for (const [key, raw] of params) {
    if (key in DEFAULT_OPTIONS) {
      const value = raw.trim() === '' ? NaN : Number(raw);
      try {
        validateOptions({ [key]: value });
        options[key] = value;
      } catch (error) {
        problems.push(`${key}=${raw} (${error.message})`);
      }
    } else if (key === 'view') {
      if (raw in VIEWS) view.view = raw;
      else problems.push(`view=${raw} (known: ${Object.keys(VIEWS).join(', ')})`);
    } else if (key === 'dictionary') {
      if (MARKER_DICTIONARIES.includes(raw)) view.dictionary = raw;
      else problems.push(`dictionary=${raw} (known: ${MARKER_DICTIONARIES.join(', ')})`);
    } else if (key === 'quads' || key === 'parallel' || key === 'markers') {
      if (raw === '0' || raw === '1') view[key] = Number(raw);
      else problems.push(`${key}=${raw} (0 or 1)`);
    } else if (key === 'layer' || key === 'level') {
      const value = Number(raw);
      if (Number.isInteger(value) && value >= 0) view[key] = value;
      else problems.push(`${key}=${raw} (a whole number ≥ 0)`);
    } else {
      problems.push(`${key} (not a setting)`);
    }
  }
  return { options, view, problems };
}

function writeHash() {
  const params = new URLSearchParams();
  for (const [key, value] of Object.entries(app.options)) {
    if (value !== DEFAULT_OPTIONS[key]) params.set(key, String(value));
  }
  for (const [key, value] of Object.entries(app.view)) {
    if (value !== VIEW_DEFAULTS[key]) params.set(key, String(value));
  }
  const hash = params.toString();
  if (hash !== location.hash.replace(/^#/, '')) {
    history.replaceState(null, '', hash ? `#${hash}` : location.pathname + location.search);
  }
}

function applyHash() {
  const { options, view, problems } = parseHash(location.hash);
  app.options = { ...DEFAULT_OPTIONS, ...options };
  app.view = view;
  if (problems.length) {
    showError(new DemoError(`Some settings in the address were not valid and the defaults are ` +
      `used instead: ${problems.join('; ')}.`), 'address');
  }
}

// ---------------------------------------------------------------- controls

function buildOptionControls() {
  $('marker-dictionary').replaceChildren(...MARKER_DICTIONARIES.map((name) => {
    const option = document.createElement('option');
    option.value = option.textContent = name;
    return option;
  }));
  const fieldset = $('options');
  const before = $('reset-options').parentElement;
  for (const [key, ui] of Object.entries(OPTION_UI)) {
    const row = document.createElement('p');
    row.className = 'field';
    const label = document.createElement('label');
    label.htmlFor = `opt-${key}`;
    label.textContent = ui.label;
    let input;
    if (ui.choices) {
      input = document.createElement('select');
      for (const [value, text] of ui.choices) {
        const option = document.createElement('option');
        option.value = String(value);
        option.textContent = text;
        input.append(option);
      }
    } else {
      input = document.createElement('input');
      input.type = 'number';
      const integer = ui.type === 'integer';
      input.min = String(ui.min);
      input.max = String(ui.max);
      input.step = integer ? '1' : 'any';
      input.inputMode = integer ? 'numeric' : 'decimal';
    }
    input.id = `opt-${key}`;
    input.name = key;
    row.append(label, input);
    const help = document.createElement('small');
    help.id = `opt-${key}-help`;
    help.textContent = `${ui.help[0].toUpperCase()}${ui.help.slice(1)}. Default ${ui.default}.`;
    input.setAttribute('aria-describedby', help.id);
    row.append(help);
    input.addEventListener('change', () => changeOption(key, input));
    fieldset.insertBefore(row, before);
  }
  $('reset-options').addEventListener('click', () => {
    app.options = { ...DEFAULT_OPTIONS };
    queueOptions(app.options);
    syncControls();
    writeHash();
  });
}

function changeOption(key, input) {
  const value = input.value.trim() === '' ? NaN : Number(input.value);
  const error = $('options-error');
  try {
    const next = validateOptions({ [key]: value }, app.options);
    input.removeAttribute('aria-invalid');
    error.hidden = true;
    app.options = next;
    queueOptions(next);
    writeHash();
  } catch (problem) {
    input.setAttribute('aria-invalid', 'true');
    error.textContent = `${OPTION_UI[key].label}: ${problem.message}. The previous value ` +
      `(${app.options[key]}) is kept.`;
    error.hidden = false;
  }
}

/** Options take effect before the next frame's detection (never under a frame in flight). */
function queueOptions(options) {
  app.pendingOptions = { ...options };
  updateViewControls();
  processFrame();
}

function syncControls() {
  for (const key of Object.keys(OPTION_UI)) {
    const input = $(`opt-${key}`);
    input.value = String(app.options[key]);
    input.removeAttribute('aria-invalid');
  }
  $('view').value = app.view.view;
  $('layer').value = String(app.view.layer);
  $('level').value = String(app.view.level);
  $('show-segments').checked = app.showSegments;
  $('show-quads').checked = !!app.view.quads;
  $('show-parallel').checked = !!app.view.parallel;
  $('show-markers').checked = !!app.view.markers;
  $('marker-dictionary').value = app.view.dictionary;
  updateViewControls();
}

function updateViewControls() {
  const bins = app.options.angleBins;
  const layer = $('layer');
  layer.max = String(bins - 1);
  const k = ((app.view.layer % bins) + bins) % bins;
  const step = 360 / bins;
  $('layer-help').textContent = `Layer ${k}: directions ${(k * step).toFixed(1)}°–` +
    `${((k + 2) * step).toFixed(1)}° (bins ${k} and ${(k + 1) % bins}).`;
  if (app.views && app.views.levels) $('level').max = String(app.views.levels);
  $('layer-row').hidden = app.view.view !== 'lineSegmentMap';
  $('level-row').hidden = app.view.view !== 'pyramid';
}

function updateSourceControls() {
  const src = app.source;
  const video = src && src.isVideo;
  $('pause').disabled = !video;
  $('pause').textContent = app.paused ? 'Play' : 'Pause';
  $('pause').setAttribute('aria-pressed', String(app.paused));
  $('step').disabled = !video || src.kind === 'webcam' || !app.paused;
  $('source-clip').classList.toggle('active', !!src && src.kind === 'clip');
  $('source-camera').classList.toggle('active', !!src && src.kind === 'webcam');
}

function download(blob, name) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}

/** The line list as exported: the hook's lastResult plus the options and the renderer. */
function exportObject() {
  if (!app.lastResult) throw new DemoError('No frame has been processed yet.');
  return { ...app.lastResult, options: app.detector ? app.detector.options : app.options,
    renderer: app.renderer };
}

function exportPng() {
  const result = app.lastResult;
  if (!result || !app.views) return Promise.reject(new DemoError('Nothing to save yet.'));
  const canvas = document.createElement('canvas');
  canvas.width = result.width;
  canvas.height = result.height;
  const ctx = canvas.getContext('2d');
  app.views.draw(app.view.view, app.view); // draw and copy in one task: the buffer is fresh
  ctx.drawImage($('gl'), 0, 0);
  ctx.drawImage($('overlay'), 0, 0);
  return new Promise((resolve) => canvas.toBlob((blob) => {
    download(blob, 'line-segment-maps.png');
    resolve(blob.size);
  }, 'image/png'));
}

function wireControls() {
  const report = (promise) => promise.catch(() => {}); // errors are already on the page
  $('alert-close').addEventListener('click', clearError);
  $('source-clip').addEventListener('click', () => {
    clearError();
    report(setSource('clip'));
  });
  $('source-camera').addEventListener('click', () => {
    clearError();
    report(setSource('webcam'));
  });
  $('camera-select').addEventListener('change', (event) => {
    report(setSource('webcam', event.target.value));
  });
  $('camera-facing').addEventListener('click', () => {
    app.facing = app.facing === 'environment' ? 'user' : 'environment';
    report(setSource('webcam'));
  });
  $('file').addEventListener('change', (event) => {
    const file = event.target.files[0];
    if (file) report(openFile(file));
  });
  $('pause').addEventListener('click', () => {
    const src = app.source;
    if (!src || !src.isVideo) return;
    app.paused = !app.paused;
    if (app.paused) src.element.pause();
    else src.element.play().catch(() => {});
    updateSourceControls();
  });
  $('step').addEventListener('click', () => {
    const src = app.source;
    if (!src || !src.isVideo || !app.paused) return;
    const video = src.element;
    video.currentTime = Math.min(video.duration || Infinity, video.currentTime + 1 / CLIP_FPS);
  });
  $('view').addEventListener('change', (event) => {
    app.view.view = event.target.value;
    updateViewControls();
    writeHash();
    render();
  });
  for (const key of ['layer', 'level']) {
    $(key).addEventListener('change', (event) => {
      const value = Number(event.target.value);
      if (!Number.isInteger(value) || value < 0) return;
      app.view[key] = value;
      writeHash();
      render();
    });
  }
  $('show-segments').addEventListener('change', (event) => {
    app.showSegments = event.target.checked;
    render();
  });
  $('marker-dictionary').addEventListener('change', (event) => {
    app.view.dictionary = event.target.value;
    writeHash();
    processFrame();
  });
  for (const kind of ['quads', 'parallel', 'markers']) {
    $(`show-${kind}`).addEventListener('change', (event) => {
      app.view[kind] = event.target.checked ? 1 : 0;
      writeHash();
      processFrame(); // an image is processed once: run it again with the primitives
    });
  }
  $('profile').addEventListener('change', (event) => {
    app.profile = event.target.checked;
    $('profile-details').open = app.profile;
    app.frameTimes = [];
    processFrame();
  });
  $('export-json').addEventListener('click', () => {
    try {
      download(new Blob([JSON.stringify(exportObject(), null, 1)], { type: 'application/json' }),
        'line-segment-maps.json');
    } catch (error) {
      showError(error);
    }
  });
  $('export-png').addEventListener('click', () => report(exportPng().catch((e) => {
    showError(e);
    throw e;
  })));
  // Drag and drop, anywhere on the page.
  const stage = $('stage');
  let depth = 0;
  const dragging = (on) => {
    stage.classList.toggle('dragging', on);
    $('drop-hint').hidden = !on;
  };
  document.addEventListener('dragenter', (event) => {
    event.preventDefault();
    depth += 1;
    dragging(true);
  });
  document.addEventListener('dragleave', () => {
    depth = Math.max(0, depth - 1);
    if (depth === 0) dragging(false);
  });
  document.addEventListener('dragover', (event) => event.preventDefault());
  document.addEventListener('drop', (event) => {
    event.preventDefault();
    depth = 0;
    dragging(false);
    const file = event.dataTransfer && event.dataTransfer.files[0];
    if (file) report(openFile(file));
  });
  window.addEventListener('hashchange', () => {
    applyHash();
    queueOptions(app.options);
    syncControls();
    render();
  });
}

// ---------------------------------------------------------------- start

async function start() {
  buildOptionControls();
  applyHash();
  syncControls();
  wireControls();
  watchContext();
  try {
    await startDetector();
  } catch (error) {
    const readable = describeStartError(error);
    showError(readable);
    say('The detector is not available in this browser.');
    throw readable;
  }
  say('Loading the demo clip…');
  await setSource('clip');
}

const ready = start();
ready.catch(() => {}); // failures are on the page; `ready` still rejects for scripts

window.lineMapsDemo = {
  ready,
  /** The current detector options. */
  get options() {
    return app.detector ? app.detector.options : { ...app.options };
  },
  /** 'webcam' | 'clip' | 'video' | 'image' (url needed for video and image). */
  setSource: (kind, url) => setSource(kind, url, url ? url.split('/').pop() : undefined),
  /** {segments: [[x1, y1, x2, y2, …SEGMENT_FIELDS]], fields, stride, count, width, height, …} */
  get lastResult() {
    return app.lastResult;
  },
  // Extras for scripts and tests.
  get source() {
    return app.source ? app.source.kind : null;
  },
  get stats() {
    return { fps: app.fps || 0, frames: app.frames, busy: app.busy, paused: app.paused,
      renderer: app.renderer, maxTextureSize: app.maxTextureSize, medianMs: median(app.frameMs) };
  },
  exportObject,
};
