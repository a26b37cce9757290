// Line Segment Maps: fast, deterministic line segment detection on the GPU (WebGL2).
// After Gernot Ziegler, "Line Segment Maps: Fast and Deterministic Line Detection on the GPU",
// GTC 2016. This module is the library's entry point; it has no runtime dependencies.
//
//   const detector = await createLineDetector(canvas, { minLength: 20 });
//   const { segments, stride, count } = detector.detect(videoElement);
//
// The pipeline is the talk's stages, in order; each is one step in ./stages/ and one folder of
// passes in ../shaders/ (1-luminance/ … 6-primitives/; ../shaders/README.md has the table):
//   1 luminance    the frame's luma (stages/luminance.js)
//   2 atoms        line hypotheses at every pixel and angle bin (stages/atoms.js)
//   3 segment-map  the atoms compacted into the node list and linked along their layers
//                  (stages/segment-map.js)
//   4 scan         the segmented scan: runs of atoms into lengths (stages/scan.js)
//   5 line-list    the segment starts compacted, fitted, scored, merged (stages/line-list.js,
//                  stages/merge.js)
//   6 primitives   quads and parallel pairs from the line list (primitives.js)
// Only the compact line list is read back; after stage 3 every pass runs over atoms only.

import { ContextLostError, getContext, readTexture, rendererInfo } from './gl.js';
import { topCount } from './histopyramid.js';
import { defaultsOf, limitsOf, validateGroup } from './options.js';
import { fetchPassSources, NODE_WIDTH, OUT_WIDTH, Programs } from './passes.js';
import { createPrimitiveStage, validateKinds, validatePrimitiveOptions } from './primitives.js';
import { validateMarkerOptions } from './markers.js';
import { HEADER_BYTES, NOISE_OFFSET, passTimer, ReadbackPool, whenDone } from './readback.js';
import { interleave, longestOf, SEGMENT_FIELDS } from './records.js';
import { sourceSize } from './source.js';
import { gradientImage, indexImage, nodeImage } from './stage-images.js';
import { AtomsStage, frameTaken } from './stages/atoms.js';
import { LineListStage, ROW_BYTES } from './stages/line-list.js';
import { LuminanceStage } from './stages/luminance.js';
import { ScanStage } from './stages/scan.js';
import { SegmentMapStage } from './stages/segment-map.js';
import { TableTextures } from './table-textures.js';

export { CapabilityError, ContextLostError, ShaderError } from './gl.js';
export { OPTION_SCHEMA } from './options.js';
export { NODE_WIDTH } from './passes.js';
export {
  PRIMITIVE_DEFAULTS, PRIMITIVE_KINDS, validatePrimitiveOptions,
} from './primitives.js';
export {
  cameraFromFov, MARKER_DEFAULTS, MARKER_DICTIONARIES, validateMarkerOptions,
} from './markers.js';
export { SEGMENT_FIELDS } from './records.js';
export { jumpSchedule, mergeSchedule, scanSchedule } from './schedules.js';

/** Default detector options (web/lib/options.schema.json holds them with their help). */
export const DEFAULT_OPTIONS = defaultsOf('detector');

/** [low, high, integer] of each detector option (validateOptions enforces them). */
export const OPTION_LIMITS = limitsOf('detector');

/** Validated copy of `options` merged over `base`; unknown keys and bad values throw. */
export function validateOptions(options = {}, base = DEFAULT_OPTIONS) {
  return validateGroup('detector', options, base);
}

/**
 * Creates a detector on a canvas (or an existing WebGL2 context).
 * Resolves once every pass has compiled: shader errors surface here, not on the first frame.
 */
export async function createLineDetector(canvasOrGl, options = {}) {
  const gl = getContext(canvasOrGl);
  let opts = validateOptions(options);
  const programs = new Programs(gl, await fetchPassSources());
  // The stages, in the order of the talk: each allocates and releases its own resources.
  const luminance = new LuminanceStage(gl);
  const atoms = new AtomsStage(gl);
  const segmentMap = new SegmentMapStage(gl);
  const scan = new ScanStage(gl);
  const lineList = new LineListStage(gl);
  // The primitive stage shares this context and reads the final line list where it lies.
  const primitiveStage = await createPrimitiveStage(gl);
  const tables = new TableTextures(gl);
  const readbacks = new ReadbackPool(gl); // detectAsync's, behind a fence
  const listReads = new ReadbackPool(gl); // detect()'s: the counts and the list's first rows
  const pixel = new Int32Array(4); // the 1-pixel read-back of a larger frame's atom count
  const maxTextureSize = gl.getParameter(gl.MAX_TEXTURE_SIZE);
  let size = null; // the frame size allocated for ({width, height}, a new object per resize)

  // What one frame leaves for the next:
  const history = {
    last: null, // { scan: the scan's result target, atomCount } of the last frame
    expectAtoms: 0, // the most atoms seen: detectAsync sizes the node list by it
    // The last frame's list and a margin: merge.mark's points, and the rows of the list that
    // detect() reads back with the counts.
    markBound: Infinity,
    largestFrame: 0, // pixels of the largest frame detect() has sized the node list for
    // detectAsync queues the primitives before this frame's list is known, so it bounds their
    // draws by the last frame's list with a margin (video frames change little), and runs them
    // again, exactly, on the rare frame that exceeds the bound: { count, longest, size }.
    primitiveBound: null,
  };
  // A detectAsync() call with primitives reads the shared line list and primitive textures
  // after its fence. Until it has, later calls wait (detectAsync) or refuse (detect), so that
  // none overwrites them: its promise while it is in flight, else null.
  let primitivesInFlight = null;

  // A lost context turns every draw into a no-op and every read-back into zeros: say so. The
  // events tell a context lost while the page was idle; isContextLost() one lost mid-frame.
  // (The page decides whether to restore: preventDefault() on webglcontextlost is its call.)
  let restored = false;
  const canvas = gl.canvas;
  const onRestored = () => { restored = true; };
  if (canvas && canvas.addEventListener) {
    canvas.addEventListener('webglcontextrestored', onRestored);
  }
  /** Throws ContextLostError when the context is lost, or was and has been restored. */
  function checkContext(method) {
    if (restored) {
      throw new ContextLostError(`${method}: the WebGL context was lost and restored, which ` +
        'freed every resource of this detector; create a new one (createLineDetector)',
      { restored: true });
    }
    if (gl.isContextLost()) {
      throw new ContextLostError(`${method}: the WebGL context is lost (GPU process crash, ` +
        'driver reset or WEBGL_lose_context); its results would be empty');
    }
  }

  /** Compiles, builds the tables and the line list for the current options (each if changed). */
  function prepare() {
    programs.compile(opts.angleBins, opts.blur);
    tables.update(opts.angleBins, opts.gap);
    if (lineList.capacity !== opts.maxSegments) lineList.resizeList(opts.maxSegments);
  }

  /** Allocates every stage for a frame size: per size, never per frame. */
  function resize(width, height) {
    if (size && size.width === width && size.height === height) return;
    if (width > maxTextureSize || height > maxTextureSize) {
      throw new RangeError(`image ${width}×${height} is larger than this GPU's ` +
        `MAX_TEXTURE_SIZE (${maxTextureSize}); downscale it first`);
    }
    if (width * height > 2 ** 24) {
      throw new RangeError(`image ${width}×${height} has more than 2^24 pixels; downscale it`);
    }
    size = null;
    luminance.resize(width, height);
    atoms.resize(width, height);
    segmentMap.resize(width, height);
    lineList.resize(segmentMap.blockGrid);
    size = { width, height };
  }

  /**
   * Grows the node list (and what stages 4 and 5 keep per node) to hold `count` atoms: to the
   * next power of two of rows; it never shrinks, so steady video allocates nothing per frame.
   */
  function ensureNodes(count) {
    const rows = Math.max(1, Math.ceil(count / NODE_WIDTH));
    if (segmentMap.rows >= rows) return;
    const capacity = 2 ** Math.ceil(Math.log2(rows));
    segmentMap.resizeNodes(capacity);
    scan.resizeNodes(capacity);
    lineList.resizeNodes(capacity);
  }

  /** Stage 1: the frame into its texture (sized for it). */
  function upload(source) {
    const { width, height } = sourceSize(source);
    resize(width, height);
    luminance.upload(source);
    return { width, height };
  }

  /** Runs `queue` with read-back buffer `read` bound as the PIXEL_PACK_BUFFER. */
  function intoBuffer(read, queue) {
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, read.buffer);
    queue();
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
  }

  /**
   * Rows of the final list read back with the counts: as many as the last frame's list and a
   * margin fill (history.markBound), by powers of two, so that a read-back buffer keeps its
   * size while the list's length varies a little.
   */
  function firstRows() {
    const bound = Math.ceil(Math.min(history.markBound, opts.maxSegments) / OUT_WIDTH);
    return Math.min(lineList.rows, 2 ** Math.ceil(Math.log2(bound)));
  }

  /**
   * Queues the final list into read-back buffer `read` after its header (the counts): its
   * first `first` rows, the three planes one after another, then with `all` its other rows
   * likewise (detectAsync: the list cannot be read again once the next frame is queued).
   */
  function queueList(read, first, all) {
    read.first = first;
    read.rest = all ? lineList.rows - first : 0;
    intoBuffer(read, () => {
      const offset = lineList.queuePlanes(HEADER_BYTES, 0, first);
      if (all) lineList.queuePlanes(offset, first, lineList.rows);
    });
  }

  /**
   * Reads `read` (queueList) once its copies have passed: the counts and the list's first rows
   * in one getBufferSubData, and the rows after them that the count needs, if they were
   * queued, in a second — in Chromium and Firefox every read is a synchronous round trip to
   * the GPU process (reading the counts and planes one at a time cost five, or four behind
   * a fence). Returns the counts, the entries (`count`, at most `maxSegments`) and the three
   * planes holding them, or `planes` null when the list is longer than what was queued.
   */
  function readList(read, maxSegments) {
    const headBytes = HEADER_BYTES + 3 * read.first * ROW_BYTES;
    const head = new ArrayBuffer(headBytes);
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, read.buffer);
    gl.getBufferSubData(gl.PIXEL_PACK_BUFFER, 0, new Uint8Array(head));
    const header = new Int32Array(head, 0, HEADER_BYTES / 4);
    const atomTotal = topCount(header, 0);
    const listTotal = topCount(header, 4);
    const count = Math.min(listTotal, maxSegments);
    const rows = Math.ceil(count / OUT_WIDTH);
    const floats = (n) => n * OUT_WIDTH * 4; // of n rows of a plane
    const firstPlane = (p) => new Float32Array(head, HEADER_BYTES + p * read.first * ROW_BYTES,
      floats(read.first));
    let planes = null;
    if (rows <= read.first) {
      planes = [0, 1, 2].map(firstPlane);
    } else if (read.rest) {
      // The rest of planes 0 and 1, and of plane 2 as many rows as the count needs.
      const more = rows - read.first;
      const tail = new ArrayBuffer((2 * read.rest + more) * ROW_BYTES);
      gl.getBufferSubData(gl.PIXEL_PACK_BUFFER, headBytes, new Uint8Array(tail));
      planes = [0, 1, 2].map((p) => {
        const plane = new Float32Array(floats(rows));
        plane.set(firstPlane(p));
        plane.set(new Float32Array(tail, p * read.rest * ROW_BYTES, floats(more)),
          floats(read.first));
        return plane;
      });
    }
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
    return { atomTotal, listTotal, count, planes, noise: header.subarray(NOISE_OFFSET / 4) };
  }

  /**
   * Runs stages 2–5 on the uploaded frame; with `profile`, waits after each pass and returns
   * per-pass milliseconds. Neither mode waits for a count on the way: the passes over the node
   * list and the line list are counted (gl.js), drawn over what is allocated, and the GPU's
   * counts decide how many rows they draw. Synchronous mode reads the atom count back (one
   * pixel) on the way only for a frame larger than any before (to size the node list for it
   * rather than run it twice), and at the end reads both counts (`atomTotal`, `listTotal`)
   * with the list's first rows, as many as the last frame's list and a margin fill (`list`:
   * readList): a frame with more atoms than the node list holds is run again by detect(), and
   * one with a longer list reads it again.
   * `async` mode ({buffer, expectedAtoms}) never waits: it leaves out atoms beyond the node
   * list and queues both counts into the read-back buffer, so the next frame can grow it.
   */
  function runPipeline(profile, async = null) {
    const timer = passTimer(gl, profile);
    const { passes } = programs;
    const { width, height } = size;
    const taken = atoms.run(passes, luminance.frame, { threshold: opts.threshold,
      faintThreshold: opts.faintThreshold, cleanThreshold: opts.cleanThreshold, blur: opts.blur,
      width, height }, timer);
    segmentMap.compact(passes, atoms.mask, timer);
    if (async) {
      ensureNodes(async.expectedAtoms);
      intoBuffer(async.buffer, () => segmentMap.queueAtoms(0));
    } else if (segmentMap.rows === 0 || width * height > history.largestFrame) {
      history.largestFrame = width * height; // a larger frame than before: a node list of its size
      ensureNodes(segmentMap.readAtoms(pixel));
    }
    segmentMap.run(passes, { gradient: atoms.gradient, noise: atoms.noise, tables, width },
      timer);
    const scanState = scan.run(passes, segmentMap,
      { tables, width, height, minLength: opts.minLength }, timer);
    lineList.run(passes, { segmentMap, scanState, startFlags: scan.startFlags,
      frame: luminance.frame, noise: atoms.noise, tables, width, height, opts,
      marked: Math.min(history.markBound, opts.maxSegments) }, timer);
    const { timings } = timer;
    if (async) {
      intoBuffer(async.buffer, () => {
        lineList.queueCount(16);
        atoms.queueNoise(NOISE_OFFSET);
      });
      return { timings, scan: scanState, taken };
    }
    // The pipeline's end: the one read-back, of the counts and the list's first rows, waits
    // for the GPU.
    const first = firstRows();
    const read = listReads.take(first * ROW_BYTES);
    intoBuffer(read, () => {
      segmentMap.queueAtoms(0);
      lineList.queueCount(16);
      atoms.queueNoise(NOISE_OFFSET);
    });
    queueList(read, first, false);
    const list = readList(read, opts.maxSegments);
    listReads.give(read);
    const { atomTotal, listTotal } = list;
    return { timings, scan: scanState, atomTotal,
      atomCount: Math.min(atomTotal, segmentMap.capacity), listTotal, list,
      frame: frameTaken(list.noise, taken) };
  }

  // --- primitives (web/lib/primitives.js) -------------------------------------------------

  /** The final line list on the GPU (after the NFA test) and the count's pyramid. */
  function finalList() {
    const planes = lineList.finalPlanes();
    return {
      ends: planes[0], shape: planes[1], extra: planes[2], capacity: opts.maxSegments,
      frame: luminance.frame, // the markers' decode samples the frame's luma
      outWidth: OUT_WIDTH, rows: lineList.rows, pyramid: lineList.pyramid.tex,
      levels: lineList.pyramid.levels, top: lineList.pyramid.top,
    };
  }

  /** Validates a primitive request up front: null when none was asked for. */
  function primitiveRequest(kinds, options, markerOptions = {}) {
    const checked = validatePrimitiveOptions(options); // a bad option throws even without kinds
    const markers = validateMarkerOptions(markerOptions);
    if (kinds === null || kinds === undefined) return null;
    return { kinds: validateKinds(kinds), options: checked, markerOptions: markers };
  }

  /**
   * Queues the primitive passes for the current line list, drawing at most `count` entries and
   * `longest` px per segment (bounds: any at or above the true ones give the same result).
   */
  function queuePrimitives(request, width, height, count, longest = null) {
    primitiveStage.run(finalList(), request.kinds, request.options,
      { width, height, count, longest, markerOptions: request.markerOptions });
  }

  const boundOf = (count, longest) => ({ count: Math.ceil(count * 1.25) + 64, longest: longest + 32 });

  // --- the two read-back paths ------------------------------------------------------------

  /** detect()'s body: run, read the counts (once more if the node list was short), read back. */
  function runAndRead(source, profile, request) {
    prepare();
    const t0 = performance.now();
    const { width, height } = upload(source);
    const t1 = performance.now();
    let run = runPipeline(profile);
    if (run.atomTotal > run.atomCount) { // more atoms than the node list holds: once more
      ensureNodes(run.atomTotal);
      const { timings: first } = run;
      run = runPipeline(profile);
      Object.entries(first).forEach(([k, v]) => { run.timings[k] = (run.timings[k] || 0) + v; });
    }
    const { timings, scan: scanState, atomCount, listTotal: total, list, frame } = run;
    history.last = { scan: scanState, atomCount };
    history.expectAtoms = Math.max(history.expectAtoms, atomCount);
    const { count } = list;
    history.markBound = Math.ceil(count * 1.25) + 64;
    const t2 = performance.now();
    // Read with the counts, or (a list longer than the last frame's bound) read again.
    const segments = list.planes ? interleave(list.planes, count) : lineList.readSegments(count);
    const t3 = performance.now();
    let found = null;
    if (request) {
      queuePrimitives(request, width, height, count, longestOf(segments));
      found = primitiveStage.read(count);
      timings.primitives = performance.now() - t3;
    }
    return {
      segments, stride: SEGMENT_FIELDS.length, fields: SEGMENT_FIELDS,
      count: segments.length / SEGMENT_FIELDS.length, total,
      width, height, atoms: atomCount, ...frame, ...found,
      timings: { ...timings, upload: t1 - t0, pipeline: t2 - t1, readback: t3 - t2,
        total: performance.now() - t0 },
    };
  }

  /** detectAsync()'s body: queue the frame (and its primitives), fence, wait, read back. */
  async function queueAndRead(source, request, timeout) {
    prepare();
    const t0 = performance.now();
    const { width, height } = upload(source);
    const read = readbacks.take(lineList.rows * ROW_BYTES);
    const maxSegments = opts.maxSegments; // as queued: setOptions may change it meanwhile
    const expectedAtoms = Math.max(history.expectAtoms, Math.ceil((width * height) / 16));
    const { scan: scanState, taken } = runPipeline(false, { buffer: read, expectedAtoms });
    queueList(read, firstRows(), true);
    const bound = request && history.primitiveBound &&
      history.primitiveBound.size === `${width}x${height}`
      ? history.primitiveBound : { count: maxSegments, longest: null };
    if (request) queuePrimitives(request, width, height, bound.count, bound.longest); // fenced
    const sync = gl.fenceSync(gl.SYNC_GPU_COMMANDS_COMPLETE, 0);
    gl.flush();
    const frameSize = size;
    const nodeCapacity = segmentMap.capacity;
    const queued = performance.now();
    try {
      await whenDone(gl, sync, timeout);
    } finally {
      gl.deleteSync(sync);
    }
    const { atomTotal, listTotal: total, count, planes, noise } = readList(read, maxSegments);
    const frame = frameTaken(noise, taken);
    history.markBound = Math.ceil(count * 1.25) + 64;
    readbacks.give(read);
    history.expectAtoms = Math.max(history.expectAtoms, atomTotal);
    if (frameSize === size) {
      history.last = { scan: scanState, atomCount: Math.min(atomTotal, nodeCapacity) };
    }
    const segments = interleave(planes, count);
    let found = null;
    if (request) {
      const longest = longestOf(segments);
      if (count > bound.count || (bound.longest !== null && longest > bound.longest)) {
        queuePrimitives(request, width, height, count, longest); // beyond the bound: again
      }
      found = primitiveStage.read(count); // the fence has passed (or this waits, once)
      history.primitiveBound = { ...boundOf(count, longest), size: `${width}x${height}` };
    }
    const t1 = performance.now();
    return {
      segments, stride: SEGMENT_FIELDS.length, fields: SEGMENT_FIELDS,
      count: segments.length / SEGMENT_FIELDS.length, total, width, height, atoms: atomTotal,
      ...frame, ...found,
      truncated: atomTotal > nodeCapacity,
      timings: { queue: queued - t0, wait: t1 - queued, total: t1 - t0 },
    };
  }

  /** The frame-sized stage textures (empty before the first frame). */
  function sizedTextures() {
    if (!size) return {};
    return { frame: luminance.frame, luminance: luminance.luminance, half: atoms.half,
      gradient: atoms.gradient, base: atoms.mask, index: segmentMap.index,
      'noise.tiles': atoms.tiles, noise: atoms.noise };
  }

  const detector = {
    gl,
    get options() { return { ...opts }; },
    /**
     * Changes options live, merged over `base` (the options in force; DEFAULT_OPTIONS to start
     * from the defaults); angleBins and blur recompile the passes, gap rebuilds the tables.
     */
    setOptions(next, base = opts) {
      const merged = validateOptions(next, base);
      const previous = opts;
      opts = merged;
      try {
        prepare();
      } catch (error) {
        opts = previous;
        throw error;
      }
    },
    /**
     * Named GPU textures of the last frame, for debug views and the primitives stage.
     * The line segment map lives on the dense node list (`nodes`: (x, y, bin) per atom, node i
     * at texel (i % NODE_WIDTH, i / NODE_WIDTH); `index` maps each pixel to (node, bin), four
     * pixels per RGBA32I texel: component c of texel (x, y) is pixel (4x + c, y)'s
     * node << 7 | bin, -1 where there is no atom; `readStage('index')` unpacks it).
     * `lineSegmentMap` is the segmented scan's result, two RGBA32I
     * textures `a` and `b` with one texel per node and slot (slot 0: layer = bin; slot 1:
     * layer = bin - 1) at (node % NODE_WIDTH, 2·⌊node / NODE_WIDTH⌋ + slot), whose node code
     * is that texel's address (row · NODE_WIDTH + column):
     * a = (next code, last node code, atom count, bits(mean x)), b = bits(mean y, cxx, cxy,
     * cyy), the run from each atom to the end of its segment. `pyramid` is the atoms'
     * HistoPyramid (levels 1.. as mip levels, each texel the counts of its four children;
     * `base` is level 0, four pixels per texel, bit c = pixel 4x + c); `startsPyramid` is the
     * line list's, over the node list (base texel c = node mortonKey(c), see starts.frag).
     */
    get textures() {
      const out = sizedTextures();
      const { last } = history;
      if (last) {
        out.lineSegmentMap = { a: last.scan.textures[0], b: last.scan.textures[1] };
        Object.assign(out, segmentMap.tex, { startFlags: scan.startFlags });
      }
      const p = segmentMap.pyramid;
      if (p) out.pyramid = { ...p.tex, levels: p.levels };
      const s = lineList.pyramid;
      if (s) out.startsPyramid = { ...s.tex, levels: s.levels };
      return out;
    },
    info() { return rendererInfo(gl); },

    /** Runs the luminance pass and reads it back: Uint8Array, one byte per pixel, top row first. */
    luminance(source) {
      checkContext('luminance');
      prepare();
      const { width, height } = upload(source);
      return luminance.read(programs.passes, width, height);
    },

    /**
     * The line list of one frame (synchronous read-back). `timings.total` covers upload to
     * read-back; with `{profile: true}` each pass is timed (each then waits for the GPU).
     */
    detect(source, { profile = false, primitives = null, primitiveOptions = {},
      markerOptions = {} } = {}) {
      const request = primitiveRequest(primitives, primitiveOptions, markerOptions);
      if (primitivesInFlight) {
        throw new Error('detect(): a detectAsync() call with primitives is still in flight; ' +
          'await it first (its line list and primitive textures are shared)');
      }
      checkContext('detect');
      const result = runAndRead(source, profile, request);
      checkContext('detect'); // lost mid-frame: the read-backs were zeros
      return result;
    },

    /**
     * The line list of one frame without stalling: the passes are queued, the compact list is
     * copied into a PIXEL_PACK_BUFFER behind a fence, and the promise resolves when it has
     * arrived (the caller's frame loop goes on meanwhile). Same result as detect(), plus
     * `truncated` when the node list was too small for this frame's atoms (it grows for the
     * next frame; detect() never truncates).
     */
    async detectAsync(source, { timeout = 5000, primitives = null, primitiveOptions = {},
      markerOptions = {} } = {}) {
      const request = primitiveRequest(primitives, primitiveOptions, markerOptions);
      while (primitivesInFlight) await primitivesInFlight;
      checkContext('detectAsync');
      if (!request) return queueAndRead(source, null, timeout);
      let finished;
      primitivesInFlight = new Promise((resolve) => { finished = resolve; });
      try {
        return await queueAndRead(source, request, timeout);
      } finally {
        primitivesInFlight = null;
        finished();
      }
    },

    /**
     * Reads back a stage of the last frame as an RGBA typed array in image space: 'gradient'
     * (gx, gy, |g|², 0), 'atoms', 'index' ((node, bin, 0, 0), -1 where there is no atom),
     * 'links', 'scan.a0' … 'scan.b1' (node codes as pixel codes (y·W + x)·2 + slot,
     * as harness/reference/ has them); or a texture as it is: 'frame', 'luminance', 'half',
     * 'base', 'noise.tiles' (16×16 tiles' counts: quiet blocks, clean blocks, sharp and strong
     * edge-width samples) and 'noise' (1×1: threshold², clean, the kernel taken 1–3, 0).
     */
    readStage(name) {
      const { last } = history;
      if (!last) throw new Error('readStage: run detect() first');
      if (['links', 'atoms'].includes(name) || name.startsWith('scan.')) {
        return nodeImage(gl, name, size, { nodes: segmentMap.tex, scan: last.scan.textures,
          atomCount: last.atomCount });
      }
      if (name === 'gradient') return gradientImage(gl, atoms.gradient, size);
      if (name === 'index') return indexImage(gl, segmentMap.index, size);
      const tex = sizedTextures()[name];
      if (!tex) throw new RangeError(`no stage texture "${name}"`);
      return readTexture(gl, tex);
    },

    /** The final line list's textures (and the pyramid holding its length), for primitives. */
    get lineList() { return finalList(); },
    /** The primitive stage's textures of the last frame (lookup maps, lists), for debug views. */
    get primitiveTextures() { return primitiveStage.textures; },

    dispose() {
      if (canvas && canvas.removeEventListener) {
        canvas.removeEventListener('webglcontextrestored', onRestored);
      }
      primitiveStage.dispose();
      [luminance, atoms, segmentMap, scan, lineList].forEach((stage) => stage.release());
      size = null;
      readbacks.release();
      listReads.release();
      tables.release();
      programs.dispose();
    },
  };
  prepare();
  return detector;
}
