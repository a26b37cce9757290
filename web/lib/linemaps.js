// Line Segment Maps: fast, deterministic line segment detection on the GPU (WebGL2).
// After Gernot Ziegler, "Line Segment Maps: Fast and Deterministic Line Detection on the GPU",
// GTC 2016. This module is the library's entry point; it has no runtime dependencies.
//
//   const detector = await createLineDetector(canvas, { minLength: 20 });
//   const { segments, stride, count } = detector.detect(videoElement);
//
// The pipeline, in the order of the talk (one file per pass in ../shaders/):
//   gradient.x, gradient.y (computed once) → atoms (the atom mask) → pyramid (compaction) →
//   gather (dense node list; each atom's bin and sub-pixel offset) → blocks, rank (pixel →
//   node map) → link (fill-in) → scan.init (one predecessor) → scan.step, scan.leap, scan.last
//   (segmented scan, jumpSchedule; the last pass flags the segment starts) → starts → pyramid
//   (the starts' HistoPyramid, over the node list) → linelist (one traversal per output segment) → merge. Only the compact line list is
//   read back; after the gather, every pass of the scan runs over atoms only.

import {
  createPass, createTarget, createTexture, deleteTarget, deleteTexture, fetchShader,
  getContext, readTexture, rendererInfo,
} from './gl.js';
import {
  createPyramid, deletePyramid, PYRAMID_DEFINES, readTop, readTotal as readPyramidTotal,
  reducePyramid as reducePyramidLevels, topCount,
} from './histopyramid.js';
import { defaultsOf, limitsOf, uniformValue, validateGroup } from './options.js';
import { sourceSize, uploadSource } from './source.js';
import { binVectors, layerOffsets, sectorBoundaries, unpackPair } from './tables.js';
// Primitives (quadrilaterals, parallel pairs): web/lib/primitives.js, run after the line list.
import { createPrimitiveStage, validateKinds, validatePrimitiveOptions } from './primitives.js';

export { CapabilityError, ShaderError } from './gl.js';
export { OPTION_SCHEMA } from './options.js';
export {
  PRIMITIVE_DEFAULTS, PRIMITIVE_KINDS, validatePrimitiveOptions,
} from './primitives.js';

/** The columns of one segment record in `detect().segments` (stride = their count). */
export const SEGMENT_FIELDS = Object.freeze([
  'x1', 'y1', 'x2', 'y2', // endpoints, pixels, pixel centres at integers, y down
  'length', // |p2 - p1|, pixels
  'angle', // direction p1 → p2 in degrees [0, 360), y down; the bright side is on its left
  'bin', // layer of the line segment map the segment was found in
  'score', // length × mean contrast / 255: the ranking
  'contrast', // mean luma difference across the line (bright minus dark side)
  'polarity', // +1 when angle < 180°, else -1: the two sides of a thin bar differ
  'atoms', // number of line atoms in the run
  'rms', // root-mean-square distance of the atoms from the fitted line, pixels
]);

/** Default detector options (web/lib/options.schema.json holds them with their help). */
export const DEFAULT_OPTIONS = defaultsOf('detector');

/** [low, high, integer] of each detector option (validateOptions enforces them). */
export const OPTION_LIMITS = limitsOf('detector');

/** Validated copy of `options` merged over `base`; unknown keys and bad values throw. */
export function validateOptions(options = {}, base = DEFAULT_OPTIONS) {
  return validateGroup('detector', options, base);
}

const MERGE_LOOKUP = ['u_blocks', 'u_starts'];
const MERGE_INPUTS = {
  'reach.rows': ['u_pyramid', 'u_shape', 'u_starts'],
  reach: ['u_pyramid', 'u_shape', 'u_dirRows', 'u_longRows', 'u_starts'],
  absorb: ['u_pyramid', 'u_ends', 'u_shape', 'u_blockMax', 'u_dirMax', 'u_long', ...MERGE_LOOKUP],
  link: ['u_pyramid', 'u_ends', 'u_shape', 'u_absorbed', ...MERGE_LOOKUP],
  mark: ['u_pyramid', 'u_links'],
  blocks: ['u_pyramid', 'u_shape', 'u_starts'],
  winner: ['u_pyramid', 'u_ends', 'u_shape', 'u_links', 'u_marks', 'u_dirMax', 'u_long',
    ...MERGE_LOOKUP],
  init: ['u_pyramid', 'u_ends', 'u_shape', 'u_absorbed', 'u_links', 'u_winners',
    'u_extra'],
  step: ['u_pyramid', 'u_ends', 'u_shape', 'u_a', 'u_b'],
  out: ['u_pyramid', 'u_ends', 'u_shape', 'u_a', 'u_b'],
};

/** Jumps of a "leap" pass (scan.leap, scan.last): each multiplies the span a node holds by 9. */
const LEAP_JUMPS = 8;
/**
 * Jumps of each pass of the merge's chains (mergeSchedule): most chains are a piece or two, so
 * a pass costs little more than its first jump, and two passes cover a list of 4096.
 */
const MERGE_JUMPS = 64;
/** Passes of two jumps (span ×3) that the scan starts with, before its leaps. */
const SCAN_DOUBLINGS = 3;

/** The passes, in the order of the talk. Each is one file in web/shaders/. */
const PASSES = [
  { name: 'luminance', file: 'luminance.frag', inputs: ['u_frame'] },
  { name: 'gradient.x', file: 'gradient_x.frag', inputs: ['u_frame'] },
  { name: 'gradient.y', file: 'gradient_y.frag', inputs: ['u_half'] },
  { name: 'atoms', file: 'atoms.frag', inputs: ['u_gradient'], ints: ['u_threshold2', 'u_width'] },
  { name: 'pyramid', file: 'pyramid.frag', inputs: ['u_below'] },
  // Level 1 of the atoms' pyramid, from their mask of four pixels a texel (atoms.frag).
  { name: 'pyramid.base', file: 'pyramid.frag', inputs: ['u_below'], defines: { PYRAMID_BASE: 2 } },
  { name: 'pyramid.top', file: 'pyramid_top.frag', inputs: ['u_below'],
    ints: ['u_levels', 'u_atlasX'] },
  {
    name: 'gather', file: 'gather.frag',
    inputs: ['u_pyramid', 'u_gradient', 'u_bins'],
    ints: ['u_levels', 'u_width'], counted: true,
  },
  {
    name: 'blocks', file: 'blocks.frag', inputs: ['u_pyramid'],
    ints: ['u_levels', 'u_blockLevel'],
  },
  {
    name: 'rank', file: 'rank.frag', inputs: ['u_pyramid', 'u_nodes', 'u_blockPrefix'],
    ints: ['u_levels', 'u_capacity', 'u_blockLevel'],
  },
  {
    name: 'link', file: 'link.frag', inputs: ['u_nodes', 'u_index', 'u_offsets'],
    ints: ['u_offsetCount'], counted: true,
  },
  {
    name: 'scan.init', file: 'scan_init.frag',
    inputs: ['u_nodes', 'u_geometry', 'u_index', 'u_links', 'u_offsets'], counted: true,
  },
  // Two jumps a pass, or LEAP_JUMPS (jumpSchedule): one file, compiled twice.
  { name: 'scan.step', file: 'scan_step.frag', inputs: ['u_a', 'u_b'], counted: true,
    defines: { JUMPS: 2 } },
  { name: 'scan.leap', file: 'scan_step.frag', inputs: ['u_a', 'u_b'], counted: true,
    defines: { JUMPS: LEAP_JUMPS } },
  {
    name: 'scan.last', file: 'scan_last.frag',
    inputs: ['u_a', 'u_b', 'u_nodes', 'u_index', 'u_links', 'u_offsets', 'u_bins'],
    ints: ['u_minLength2', 'u_offsetCount'], counted: true, defines: { JUMPS: LEAP_JUMPS },
  },
  {
    name: 'starts', file: 'starts.frag', inputs: ['u_pyramid', 'u_flags'],
    ints: ['u_levels', 'u_nodeCount'],
  },
  {
    name: 'linelist', file: 'linelist.frag',
    inputs: ['u_pyramid', 'u_flags', 'u_nodes', 'u_geometry', 'u_a', 'u_b', 'u_bins', 'u_frame'],
    ints: ['u_levels', 'u_maxSegments', 'u_outWidth'], counted: true,
  },
  // merge.reach.rows and merge.reach are the two stages of merge_reach.frag (REACH_STAGE 0, 1):
  // one program each, as SwiftShader would run both stages' arithmetic in one.
  ...['blocks', 'reach.rows', 'reach', 'absorb', 'link', 'mark', 'winner', 'init', 'step',
    'out'].map((pass) => ({ pass, step: pass.split('.')[0] })).map(({ pass, step }) => ({
    name: `merge.${pass}`, file: `merge_${step}.frag`,
    inputs: ['u_pyramid', 'u_ends', 'u_shape', 'u_blockMax', 'u_dirRows', 'u_dirMax',
      'u_longRows', 'u_long',
      'u_absorbed', 'u_links', 'u_marks',
      'u_winners', 'u_extra', 'u_a', 'u_b', ...MERGE_LOOKUP]
      .filter((input) => MERGE_INPUTS[pass].includes(input)),
    ints: ['u_levels', 'u_maxSegments', 'u_outWidth', 'u_blockLevel', 'u_size', 'u_marked',
      'u_imageSize'],
    // Over the line list's rows only, as many as its pyramid counts (see listRows).
    counted: ['absorb', 'link', 'winner', 'init', 'step', 'out'].includes(step),
    // merge.mark scatters points (merge_mark.vert): a mark at each segment's successor.
    vertexFile: step === 'mark' ? 'merge_mark.vert' : null,
    // merge.step and merge.out make MERGE_JUMPS jumps (mergeSchedule): most chains are a piece
    // or two; merge.out is the last pass, which writes the merged list.
    defines: { ...(['step', 'out'].includes(step) ? { JUMPS: MERGE_JUMPS } : {}),
      ...(step === 'reach' ? { REACH_STAGE: pass === 'reach' ? 1 : 0 } : {}) },
  })),
];

/** Capacity of merge.reach's list of long absorbers and predecessors (a define: merge.glsl). */
const LONG_CAP = 256;

/**
 * Pyramid level of the blocks whose atom prefixes "blocks" computes (16×16 pixels); at most 4,
 * the ancestors rank.frag takes a cell's block from.
 */
const BLOCK_LEVEL = 4;

/** Width of the dense node list texture (node i at (i % NODE_WIDTH, i / NODE_WIDTH)). */
export const NODE_WIDTH = 1024;
// The index map's entries are node << INDEX_BIN_BITS | bin (see packed.glsl).
const INDEX_BIN_BITS = 7;

const OUT_WIDTH = 256;
/** log2 of NODE_WIDTH and OUT_WIDTH: the shaders divide by shifts (nodes.glsl, merge.glsl). */
const NODE_SHIFT = Math.log2(NODE_WIDTH);
const OUT_SHIFT = Math.log2(OUT_WIDTH);

const NO_MARK = new Int32Array(4); // what merge.mark clears its target to
const DIR_BUCKETS = 64; // direction buckets of merge.reach (a define: merge.glsl), a power of 2
// The layout constants every pass is compiled with (defines), so JS and GLSL share one value.
const SHADER_CONSTANTS = Object.freeze({
  NODE_WIDTH, NODE_SHIFT, OUT_SHIFT, DIR_BUCKETS, LONG_CAP, ...PYRAMID_DEFINES,
});

/**
 * The pointer-jumping schedule for chains of up to `length` elements: the jumps of each pass
 * (at least one pass). The first `doublings` passes jump twice (span ×3), the rest `leap`
 * times (LEAP_JUMPS: ×9), until the span covers `length`; the last pass always leaps (the
 * scan's, scan.last, also flags the segment starts). A jump costs little once the runs of a
 * whole 2×2 fragment group have ended (the loop stops: pointer_jump.glsl), so the passes where
 * most runs have ended leap: on the speed frame at 640×480, 42 % of the scan's 2×2 fragment
 * groups still hold an unfinished run after two passes, 18 % after three, 7 % after four.
 */
export function jumpSchedule(length, doublings, leap = LEAP_JUMPS) {
  const schedule = [];
  for (let covered = 1; covered < length || schedule.length === 0;) {
    const jumps = schedule.length < doublings ? 2 : leap;
    schedule.push(jumps);
    covered *= jumps + 1;
  }
  schedule[schedule.length - 1] = leap; // the last pass leaps (scan.last does)
  return schedule;
}

/** The merge's schedule for a list of `length` entries: passes of MERGE_JUMPS jumps. */
export function mergeSchedule(length) {
  return jumpSchedule(length, 0, MERGE_JUMPS);
}

/** The segmented scan's schedule: it covers any run of up to W + H atoms. */
export function scanSchedule(width, height) {
  return jumpSchedule(width + height, SCAN_DOUBLINGS);
}

/**
 * Creates a detector on a canvas (or an existing WebGL2 context).
 * Resolves once every pass has compiled: shader errors surface here, not on the first frame.
 */
export async function createLineDetector(canvasOrGl, options = {}) {
  const gl = getContext(canvasOrGl);
  let opts = validateOptions(options);
  const sources = await Promise.all(PASSES.map(async (pass) => {
    const fragment = await fetchShader(pass.file);
    if (!pass.vertexFile) return fragment;
    return { ...fragment, vertex: { file: pass.vertexFile, ...await fetchShader(pass.vertexFile) } };
  }));
  let passes = {};
  let compiledKey = null;

  // The passes are compiled for the angle bins and the gradient kernel (BLUR, see kernels.glsl),
  // so changing either recompiles.
  function compile() {
    const key = `${opts.angleBins}/${opts.blur}`;
    if (compiledKey === key) return;
    const next = {};
    try {
      PASSES.forEach((pass, i) => {
        next[pass.name] = createPass(gl, {
          ...pass, ...sources[i],
          defines: { ANGLE_BINS: opts.angleBins, BLUR: opts.blur, ...SHADER_CONSTANTS,
            ...pass.defines },
        });
      });
    } catch (error) {
      Object.values(next).forEach((p) => p.dispose());
      throw error;
    }
    Object.values(passes).forEach((p) => p.dispose());
    passes = next;
    compiledKey = key;
  }

  const maxTextureSize = gl.getParameter(gl.MAX_TEXTURE_SIZE);
  let size = null;
  let textures = {};
  let targets = {};
  let tables = null;
  let output = null;
  let pyramid = null;

  function buildTables() {
    if (tables) {
      deleteTexture(gl, tables.offsets);
      deleteTexture(gl, tables.bins);
    }
    const bins = opts.angleBins;
    const offsets = layerOffsets(bins, opts.gap);
    const count = offsets[0].length;
    const offsetData = new Int32Array(count * bins * 4);
    offsets.forEach((layer, k) => layer.forEach(([dx, dy], i) => {
      offsetData.set([dx, dy, 0, 0], (k * count + i) * 4);
    }));
    const boundaries = sectorBoundaries(bins);
    const { centres, layers } = binVectors(bins);
    const binData = new Float32Array(bins * 2 * 4);
    for (let j = 0; j < bins; j++) {
      binData.set([boundaries[j][0], boundaries[j][1], centres[j][0], centres[j][1]], j * 4);
      binData.set([layers[j][0], layers[j][1], 0, 0], (bins + j) * 4);
    }
    const offsetTex = createTexture(gl, 'tables.offsets', count, bins, 'rgba32i');
    upload2D(offsetTex, offsetData);
    const binTex = createTexture(gl, 'tables.bins', bins, 2, 'rgba32f');
    upload2D(binTex, binData);
    tables = { offsets: offsetTex, bins: binTex, offsetCount: count, key: `${bins}/${opts.gap}` };
  }

  function upload2D(tex, data) {
    gl.bindTexture(gl.TEXTURE_2D, tex.texture);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, tex.width, tex.height, gl[tex.spec[1]],
      gl[tex.spec[2]], data);
    gl.bindTexture(gl.TEXTURE_2D, null);
  }

  function releaseOutput() {
    if (!output) return;
    output.all.forEach((t) => deleteTexture(gl, t));
    [output.target, output.mergedTarget, output.merge.absorbedTarget, output.merge.linksTarget,
      output.merge.winnersTarget, output.merge.marksTarget, output.merge.reachRowsTarget,
      output.merge.reachTarget,
      output.merge.ping, output.merge.pong]
      .forEach((t) => deleteTarget(gl, t));
    output = null;
  }

  function buildOutput() {
    releaseOutput();
    const rows = Math.ceil(opts.maxSegments / OUT_WIDTH);
    const t = (name, format) => createTexture(gl, name, OUT_WIDTH, rows, format);
    const texs = ['ends', 'shape', 'extra'].map((name) => t(`linelist.${name}`, 'rgba32f'));
    const starts = t('linelist.starts', 'rgba32f'); // start pixels, for the merge's lookup
    const merged = ['ends', 'shape', 'extra'].map((name) => t(`merged.${name}`, 'rgba32f'));
    const m = {
      absorbed: t('merge.absorbed', 'rgba32i'),
      links: t('merge.links', 'rgba32i'), winners: t('merge.winners', 'rgba32i'),
      marks: t('merge.marks', 'r32i'),
      // merge.reach's two stages write two targets of one size each: per list row, the
      // direction maxima (four buckets a texel) and the count of long ones (column 0); then
      // the maxima (the first DIR_BUCKETS / 4 texels) and the long list.
      dirRows: createTexture(gl, 'merge.reach.dir.rows', DIR_BUCKETS / 4, rows, 'rgba32f'),
      longRows: createTexture(gl, 'merge.reach.long.rows', DIR_BUCKETS / 4, rows, 'r32f'),
      dirMax: createTexture(gl, 'merge.reach.dir', LONG_CAP, 1, 'rgba32f'),
      long: createTexture(gl, 'merge.reach.long', LONG_CAP, 1, 'rgba32f'),
      a: [t('merge.ping.a', 'rgba32i'), t('merge.pong.a', 'rgba32i')],
      b: [t('merge.ping.b', 'rgba32f'), t('merge.pong.b', 'rgba32f')],
    };
    const all = [...texs, starts, ...merged, m.absorbed, m.links, m.winners, m.marks, m.dirRows,
      m.dirMax, m.longRows, m.long, ...m.a, ...m.b];
    output = {
      textures: texs, starts, merged, rows, capacity: opts.maxSegments, all,
      target: createTarget(gl, 'linelist', [...texs, starts]),
      mergedTarget: createTarget(gl, 'merged', merged),
      merge: {
        ...m,
        absorbedTarget: createTarget(gl, 'merge.absorbed', [m.absorbed]),
        linksTarget: createTarget(gl, 'merge.links', [m.links]),
        winnersTarget: createTarget(gl, 'merge.winners', [m.winners]),
        marksTarget: createTarget(gl, 'merge.marks', [m.marks]),
        reachRowsTarget: createTarget(gl, 'merge.reach.rows', [m.dirRows, m.longRows]),
        reachTarget: createTarget(gl, 'merge.reach', [m.dirMax, m.long]),
        ping: createTarget(gl, 'merge.ping', [m.a[0], m.b[0]]),
        pong: createTarget(gl, 'merge.pong', [m.a[1], m.b[1]]),
      },
    };
  }

  // The HistoPyramid (histopyramid.js) over the atom mask `textures.base` (four pixels per
  // texel, atoms.frag): it compacts the atoms into the node list (the segment starts have their
  // own pyramid over the node list, nodes.pyramid).
  function buildPyramid(width, height) {
    const p = createPyramid(gl, 'pyramid', width, height);
    // Per 16×16 block, the atoms before it (see blocks.frag); one texel per block-level cell.
    const blockLevel = Math.min(BLOCK_LEVEL, p.levels);
    const blockTex = createTexture(gl, 'pyramid.blocks', Math.max(1, p.paddedWidth >> blockLevel),
      Math.max(1, p.paddedHeight >> blockLevel), 'r32i');
    // Per block, the longest segment starting there (merge.blocks), for merge.absorb.
    const maxTex = createTexture(gl, 'merge.blocks.max', blockTex.width, blockTex.height, 'r32f');
    // Per block, the range of the line list that starts there (merge.blocks), for the merge.
    const listTex = createTexture(gl, 'merge.blocks', blockTex.width, blockTex.height, 'rg32i');
    return { ...p, blockLevel, blocks: createTarget(gl, 'pyramid.blocks', [blockTex]),
      listBlocks: createTarget(gl, 'merge.blocks', [listTex, maxTex]) };
  }

  // Allocate per size, never per frame.
  function resize(width, height) {
    if (size && size.width === width && size.height === height) return;
    if (width > maxTextureSize || height > maxTextureSize) {
      throw new RangeError(`image ${width}×${height} is larger than this GPU's ` +
        `MAX_TEXTURE_SIZE (${maxTextureSize}); downscale it first`);
    }
    if (width * height > 2 ** 24) {
      throw new RangeError(`image ${width}×${height} has more than 2^24 pixels; downscale it`);
    }
    releaseSized();
    const t = (name, format) => createTexture(gl, name, width, height, format);
    // Four pixels per texel (see packed.glsl).
    const quarter = (name) => createTexture(gl, name, Math.ceil(width / 4), height, 'rgba32i');
    textures = {
      frame: t('frame', 'rgba8'),
      luminance: t('luminance', 'r32f'),
      half: quarter('gradient.half'),
      gradient: quarter('gradient'),
      base: createTexture(gl, 'pyramid.base', Math.ceil(width / 4), height, 'r32i'), // atoms.frag
      index: quarter('index'), // (node, bin) per pixel, four pixels per texel (rank.frag)
    };
    targets = {
      luminance: createTarget(gl, 'luminance', [textures.luminance]),
      half: createTarget(gl, 'gradient.half', [textures.half]),
      gradient: createTarget(gl, 'gradient', [textures.gradient]),
      atoms: createTarget(gl, 'atoms', [textures.base]),
      index: createTarget(gl, 'index', [textures.index]),
    };
    pyramid = buildPyramid(width, height);
    size = { width, height };
  }

  // The dense node list: NODE_WIDTH wide, as many rows as the atoms need; it grows (to the next
  // power of two of rows) and never shrinks, so steady video allocates nothing per frame.
  let nodes = null;
  function ensureNodes(count) {
    const rows = Math.max(1, Math.ceil(count / NODE_WIDTH));
    if (nodes && nodes.rows >= rows) return;
    releaseNodes();
    const capacity = 2 ** Math.ceil(Math.log2(rows));
    const t = (name, format) => createTexture(gl, name, NODE_WIDTH, capacity, format);
    const tex = {
      nodes: t('nodes', 'rgba32i'),
      geometry: t('nodes.geometry', 'rgba32f'),
      links: t('links', 'rgba32i'),
    };
    // The scan's state, one texel per node and slot (codeTexel in nodes.glsl): two rows per
    // row of nodes.
    const scanSet = (tag) => ['a', 'b'].map((n) => createTexture(gl, `scan.${tag}.${n}`,
      NODE_WIDTH, 2 * capacity, 'rgba32i'));
    const ping = scanSet('ping');
    const pong = scanSet('pong');
    // Per node code, whether it starts a segment: the third target of the scan's last pass.
    tex.startFlags = createTexture(gl, 'starts.flags', NODE_WIDTH, 2 * capacity, 'r32i');
    // The line list's HistoPyramid runs over the node list in node order (the order of the
    // atoms' pyramid: Morton order of their pixels): its base texel c is node mortonKey(c)
    // (histopyramid.glsl), on a square base of at least the node capacity. Its level 1 is
    // drawn from the start flags ("starts"); there is no base texture.
    const side = 2 ** Math.ceil(Math.log2(NODE_WIDTH * capacity) / 2);
    nodes = {
      rows: capacity, tex, ping, pong, pyramid: createPyramid(gl, 'starts.pyramid', side, side),
      targets: {
        gather: createTarget(gl, 'gather', [tex.nodes, tex.geometry]),
        links: createTarget(gl, 'links', [tex.links]),
        ping: createTarget(gl, 'scan.ping', ping),
        pong: createTarget(gl, 'scan.pong', pong),
        pingLast: createTarget(gl, 'scan.ping.last', [...ping, tex.startFlags]),
        pongLast: createTarget(gl, 'scan.pong.last', [...pong, tex.startFlags]),
      },
    };
  }

  function releaseNodes() {
    if (!nodes) return;
    Object.values(nodes.targets).forEach((t) => deleteTarget(gl, t));
    Object.values(nodes.tex).forEach((t) => deleteTexture(gl, t));
    nodes.ping.concat(nodes.pong).forEach((t) => deleteTexture(gl, t));
    deletePyramid(gl, nodes.pyramid);
    nodes = null;
  }

  function releaseSized() {
    Object.values(targets).forEach((t) => deleteTarget(gl, t));
    Object.values(textures).forEach((t) => deleteTexture(gl, t));
    if (pyramid) {
      deletePyramid(gl, pyramid);
      [pyramid.blocks, pyramid.listBlocks].forEach((t) => {
        t.textures.forEach((tex) => deleteTexture(gl, tex));
        deleteTarget(gl, t);
      });
    }
    targets = {};
    textures = {};
    pyramid = null;
    size = null;
  }

  function upload(source) {
    const { width, height } = sourceSize(source);
    resize(width, height);
    uploadSource(gl, textures.frame, source);
    return { width, height };
  }

  function prepare() {
    compile();
    if (!tables || tables.key !== `${opts.angleBins}/${opts.gap}`) buildTables();
    if (!output || output.capacity !== opts.maxSegments) buildOutput();
  }

  const syncPixel = new Int32Array(4);
  const syncFloat = new Float32Array(4);
  function sync(target) {
    gl.bindFramebuffer(gl.FRAMEBUFFER, target.framebuffer);
    const tex = target.textures[0];
    if (tex.spec[1].endsWith('_INTEGER')) {
      gl.readPixels(0, 0, 1, 1, gl.RGBA_INTEGER, gl.INT, syncPixel);
    } else {
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.FLOAT, syncFloat);
    }
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  }

  const pyramidPasses = () => ({ base: passes['pyramid.base'], level: passes.pyramid,
    top: passes['pyramid.top'] });

  /** The count at the top of a HistoPyramid (a 1-pixel read-back: it waits for the GPU). */
  const readTotal = (p = pyramid) => readPyramidTotal(gl, p, syncPixel);


  // The targets of the passes over the node list and the line list (allocated for their
  // capacity), carrying the pyramid whose top counts their elements, so that a `counted` pass
  // (gl.js) draws only as many rows as the GPU counted: no pass waits for a count.
  function countedRows(target, { p, cap, rowWidth, rowsPer = 1 }) {
    return { ...target, count: { pyramid: p.tex, top: p.top, cap, rowWidth, rowsPer } };
  }

  const nodeRows = (target) => countedRows(target,
    { p: pyramid, cap: nodes.rows * NODE_WIDTH, rowWidth: NODE_WIDTH });
  // The scan's targets hold two rows (the two slots) per row of nodes: codeTexel in nodes.glsl.
  const codeRows = (target) => countedRows(target,
    { p: pyramid, cap: nodes.rows * NODE_WIDTH, rowWidth: NODE_WIDTH, rowsPer: 2 });
  const listRows = (target) => countedRows(target,
    { p: nodes.pyramid, cap: opts.maxSegments, rowWidth: OUT_WIDTH });

  /**
   * Runs every pass; with `profile`, waits after each and returns per-pass milliseconds.
   * Neither mode waits for a count on the way: the passes over the node list and the line list
   * are counted (gl.js), drawn over what is allocated, and the GPU's counts decide how many
   * rows they draw. Synchronous mode reads the atom count back (one pixel) on the way only for
   * a frame larger than any before (to size the node list for it rather than run it twice),
   * and at the end reads both counts (`atomTotal`, `listTotal`): a frame with more atoms than
   * the node list holds is run again by detect().
   * `async` mode never waits: it leaves out atoms beyond the node list and queues both counts
   * for an asynchronous read, so the next frame can grow it.
   */
  function runPipeline(profile, async = null) {
    const timings = {};
    let mark = performance.now();
    const done = (name, target) => {
      if (!profile) return;
      sync(target);
      const now = performance.now();
      timings[name] = (timings[name] || 0) + (now - mark);
      mark = now;
    };
    const { width, height } = size;
    const tex = textures;
    const common = { u_offsets: tables.offsets, u_bins: tables.bins };

    // 1–2. The gradient, once; the line atoms and their mask (the HistoPyramid base).
    passes['gradient.x'].run(targets.half, { u_frame: tex.frame });
    done('gradient.x', targets.half);
    passes['gradient.y'].run(targets.gradient, { u_half: tex.half });
    done('gradient.y', targets.gradient);
    const gradientInputs = { u_gradient: tex.gradient };
    passes.atoms.run(targets.atoms, gradientInputs,
      { u_threshold2: uniformValue('detector', 'threshold', opts.threshold), u_width: width });
    done('atoms', targets.atoms);

    // Stream compaction of the atoms into the dense node list, and its inverse map.
    const reduced = (target) => done('pyramid', target);
    reducePyramidLevels(gl, pyramid, pyramidPasses(), textures.base, reduced, 1);
    if (async) {
      ensureNodes(async.expectedAtoms);
      readTotalInto(async.buffer, 0);
    } else if (!nodes || width * height > largestFrame) {
      largestFrame = width * height; // a larger frame than before: a node list of its size
      ensureNodes(readTotal());
    }
    const capacity = nodes.rows * NODE_WIDTH;
    const nt = nodes.targets;
    const pyramidInputs = { u_pyramid: pyramid.tex };
    passes.gather.run(nodeRows(nt.gather),
      { ...pyramidInputs, ...gradientInputs, ...common },
      { u_levels: pyramid.levels, u_width: width });
    done('gather', nt.gather);
    const { blockLevel } = pyramid;
    passes.blocks.run(pyramid.blocks, pyramidInputs,
      { u_levels: pyramid.levels, u_blockLevel: blockLevel });
    done('blocks', pyramid.blocks);
    passes.rank.run(targets.index, { ...pyramidInputs, u_nodes: nodes.tex.nodes,
      u_blockPrefix: pyramid.blocks.textures[0] },
    { u_levels: pyramid.levels, u_capacity: capacity, u_blockLevel: blockLevel });
    done('rank', targets.index);

    // 3. Fill-in and successors, one predecessor per node.
    const nodeInputs = { u_nodes: nodes.tex.nodes, u_index: tex.index, ...common };
    passes.link.run(nodeRows(nt.links), nodeInputs,
      { u_offsetCount: tables.offsetCount });
    done('link', nt.links);

    // 4. The segmented scan, by pointer jumping; its start keeps a successor only where this
    // node is the successor's one predecessor.
    const linkInputs = { ...nodeInputs, u_links: nodes.tex.links };
    passes['scan.init'].run(codeRows(nt.ping),
      { ...linkInputs, u_geometry: nodes.tex.geometry });
    done('scan.init', nt.ping);
    let read = nt.ping;
    let write = nt.pong;
    const schedule = scanSchedule(width, height);
    schedule.forEach((jumps, i) => {
      const [a, b] = read.textures;
      if (i < schedule.length - 1) {
        passes[jumps === 2 ? 'scan.step' : 'scan.leap'].run(codeRows(write),
          { u_a: a, u_b: b });
        done('scan.step', write);
      } else {
        // 5. The line list: the last pass also flags the segment starts, then their
        // HistoPyramid, one traversal per segment.
        write = write === nt.ping ? nt.pingLast : nt.pongLast;
        passes['scan.last'].run(codeRows(write), { ...linkInputs, u_a: a, u_b: b },
          { u_minLength2: uniformValue('detector', 'minLength', opts.minLength),
            u_offsetCount: tables.offsetCount });
        done('scan.last', write);
      }
      [read, write] = [write, read];
    });
    const scan = { u_a: read.textures[0], u_b: read.textures[1] };
    const list = nodes.pyramid;
    passes.starts.run(list.framebuffers[1], { u_pyramid: pyramid.tex, u_flags: nodes.tex.startFlags },
      { u_levels: pyramid.levels, u_nodeCount: capacity });
    done('starts', list.framebuffers[1]);
    // Level 1 is drawn from the flags: no base mask.
    reducePyramidLevels(gl, list, pyramidPasses(), null, reduced, 2);
    const listInputs = { u_pyramid: list.tex };
    passes.linelist.run(listRows(output.target), {
      ...listInputs, u_flags: nodes.tex.startFlags,
      u_nodes: nodes.tex.nodes, u_geometry: nodes.tex.geometry,
      ...scan, ...common, u_frame: tex.frame,
    }, { u_levels: list.levels, u_maxSegments: opts.maxSegments, u_outWidth: OUT_WIDTH,
      u_minScore: opts.mergeGap >= 0 ? 0 : opts.minScore }); // the merge filters its chains
    done('linelist', output.target);
    if (opts.mergeGap >= 0) runMerge(listInputs, done);
    if (async) {
      readTotalInto(async.buffer, 1, list);
      return { timings, scan: read };
    }
    // The pipeline's end: the first 1-pixel read-back waits for the GPU.
    const atomTotal = readTotal();
    const listTotal = readTotal(list);
    return { timings, scan: read, atomTotal, atomCount: Math.min(atomTotal, capacity), listTotal };
  }

  /**
   * Joins collinear pieces of the line list and absorbs double reports: one thread per segment
   * searching only the blocks near its line (the line list is in Morton order of the starts, so
   * each block's segments are one range of it), then pointer jumping over the chains.
   */
  function runMerge(pyramidInputs, done) {
    const m = output.merge;
    const { rows } = output;
    // merge.mark scatters a point per entry it covers: as many as the last frame's list and a
    // margin (markBound), since the length is not known yet (the capacity's 4096 points cost
    // ≈ 3 ms on SwiftShader); on a longer list merge.winner searches without the marks (exact
    // either way, see merge_winner.frag).
    const marked = Math.min(markBound, opts.maxSegments);
    const [ends, shape, extra] = output.textures;
    const u = { u_levels: nodes.pyramid.levels, u_maxSegments: opts.maxSegments,
      u_outWidth: OUT_WIDTH, u_bridge: opts.mergeGap, u_blockLevel: pyramid.blockLevel,
      u_imageSize: [size.width, size.height] };
    // Per block of pixels, the range of the line list starting there: the spatial lookup.
    passes['merge.blocks'].run(pyramid.listBlocks, { ...pyramidInputs, u_shape: shape,
      u_starts: output.starts }, u);
    done('merge', pyramid.listBlocks);
    const [blockRanges, blockMax] = pyramid.listBlocks.textures;
    const list = { ...pyramidInputs, u_ends: ends, u_shape: shape,
      u_blocks: blockRanges, u_starts: output.starts };
    // The cones' reach, in two stages: per list row, then over the rows.
    passes['merge.reach.rows'].run(m.reachRowsTarget, list, u);
    passes['merge.reach'].run(m.reachTarget, { ...list, u_dirRows: m.dirRows,
      u_longRows: m.longRows }, u);
    done('merge', m.reachTarget);
    passes['merge.absorb'].run(listRows(m.absorbedTarget), { ...list, u_blockMax: blockMax,
      u_dirMax: m.dirMax, u_long: m.long }, u);
    done('merge', m.absorbedTarget);
    passes['merge.link'].run(listRows(m.linksTarget), { ...list, u_absorbed: m.absorbed }, u);
    done('merge', m.linksTarget);
    passes['merge.mark'].run(m.marksTarget, { ...pyramidInputs, u_links: m.links },
      { ...u, u_size: [OUT_WIDTH, rows] }, { points: marked, clear: NO_MARK });
    done('merge', m.marksTarget);
    passes['merge.winner'].run(listRows(m.winnersTarget), { ...list, u_links: m.links,
      u_marks: m.marks, u_dirMax: m.dirMax, u_long: m.long }, { ...u, u_marked: marked });
    done('merge', m.winnersTarget);
    passes['merge.init'].run(listRows(m.ping), { ...list, u_links: m.links, u_winners: m.winners,
      u_absorbed: m.absorbed, u_extra: extra }, u);
    let read = m.ping;
    let write = m.pong;
    // As often as the longest chain the list can hold needs (a pass changes nothing once every
    // chain is covered).
    const schedule = mergeSchedule(opts.maxSegments + 1);
    for (let i = 0; i < schedule.length - 1; i++) {
      passes['merge.step'].run(listRows(write),
        { ...list, u_a: read.textures[0], u_b: read.textures[1] }, u);
      [read, write] = [write, read];
    }
    // The last pass of jumps writes the merged list.
    passes['merge.out'].run(listRows(output.mergedTarget), { ...list, u_a: read.textures[0],
      u_b: read.textures[1] }, { ...u, u_minScore: opts.minScore });
    done('merge', output.mergedTarget);
  }

  /**
   * Reads `rows` rows of plane p (0 ends, 1 shape, 2 extra) of the final line list — merged when
   * merging is on — through its own multi-target framebuffer, into `dest` (a Float32Array, or
   * a byte offset into the bound PIXEL_PACK_BUFFER).
   */
  function readPlane(p, rows, dest) {
    gl.bindFramebuffer(gl.FRAMEBUFFER, finalTarget().framebuffer);
    gl.readBuffer(gl.COLOR_ATTACHMENT0 + p);
    gl.readPixels(0, 0, OUT_WIDTH, rows, gl.RGBA, gl.FLOAT, dest);
    gl.readBuffer(gl.COLOR_ATTACHMENT0);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  }

  /** The target that holds the final line list: the merged one when merging is on. */
  function finalTarget() {
    return opts.mergeGap >= 0 ? output.mergedTarget : output.target;
  }

  // --- asynchronous read-back: fenceSync + PIXEL_PACK_BUFFER, nothing waits for the GPU ---
  // Layout of one read-back buffer: [atom total, segment total] as RGBA int32 pixels (32 bytes),
  // then the three output planes of the whole line list capacity.
  const HEADER_BYTES = 32;
  const freeBuffers = [];
  let bufferBytes = 0;

  function takeBuffer() {
    const planeBytes = OUT_WIDTH * output.rows * 16;
    const bytes = HEADER_BYTES + 3 * planeBytes;
    if (bytes !== bufferBytes) {
      freeBuffers.forEach((b) => gl.deleteBuffer(b));
      freeBuffers.length = 0;
      bufferBytes = bytes;
    }
    let buffer = freeBuffers.pop();
    if (!buffer) { // allocated once per capacity, then reused frame after frame
      buffer = gl.createBuffer();
      gl.bindBuffer(gl.PIXEL_PACK_BUFFER, buffer);
      gl.bufferData(gl.PIXEL_PACK_BUFFER, bytes, gl.STREAM_READ);
      gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
    }
    return { buffer, bytes, planeBytes };
  }

  function readTotalInto(read, slot, p = pyramid) {
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, read.buffer);
    readTop(gl, p, slot * 16);
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
  }

  function readPlanesInto(read) {
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, read.buffer);
    for (let p = 0; p < 3; p++) readPlane(p, output.rows, HEADER_BYTES + p * read.planeBytes);
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
  }

  /** Resolves once the fence has passed, polling without blocking the page. */
  function whenDone(sync, timeoutMs) {
    const start = performance.now();
    return new Promise((resolve, reject) => {
      const poll = () => {
        const status = gl.clientWaitSync(sync, 0, 0);
        if (status === gl.ALREADY_SIGNALED || status === gl.CONDITION_SATISFIED) {
          resolve();
        } else if (status === gl.WAIT_FAILED || gl.isContextLost()) {
          reject(new Error('detectAsync: the GPU read-back failed (WebGL context lost?)'));
        } else if (performance.now() - start > timeoutMs) {
          reject(new Error(`detectAsync: the GPU did not finish within ${timeoutMs} ms`));
        } else {
          setTimeout(poll, 1);
        }
      };
      poll();
    });
  }

  /**
   * Interleaves the three output planes into records of SEGMENT_FIELDS, dropping the merged-away
   * pieces (written as zero length by merge.out).
   */
  function interleave(planes, count) {
    const stride = SEGMENT_FIELDS.length;
    const segments = new Float32Array(count * stride);
    let kept = 0;
    for (let i = 0; i < count; i++) {
      if (planes[1][i * 4] <= 0) continue; // length
      for (let p = 0; p < 3; p++) {
        for (let c = 0; c < 4; c++) segments[kept * stride + p * 4 + c] = planes[p][i * 4 + c];
      }
      kept += 1;
    }
    return kept === count ? segments : segments.slice(0, kept * stride);
  }

  function readSegments(count) {
    const rows = Math.ceil(count / OUT_WIDTH);
    if (rows === 0) return new Float32Array(0);
    const planes = [0, 1, 2].map((p) => {
      const plane = new Float32Array(OUT_WIDTH * rows * 4);
      readPlane(p, rows, plane);
      return plane;
    });
    return interleave(planes, count);
  }

  let last = null; // { scan target, atomCount } of the last frame
  let expectAtoms = 0; // the most atoms seen: detectAsync sizes the node list by it
  let markBound = Infinity; // the last frame's list and a margin: merge.mark's points
  let largestFrame = 0; // pixels of the largest frame detect() has sized the node list for

  /** A four-pixels-per-texel texture (packed.glsl) in image space, `decode(v)` per pixel. */
  function unpackQuarter(tex, decode) {
    const { width, height } = size;
    const packed = readTexture(gl, tex);
    const out = new Int32Array(width * height * 4);
    for (let y = 0; y < height; y++) {
      for (let x = 0; x < width; x++) {
        out.set(decode(packed[(y * tex.width + (x >> 2)) * 4 + (x & 3)]), (y * width + x) * 4);
      }
    }
    return out;
  }

  // The index map: (node, bin, 0, 0) per pixel, (-1, -1) where there is no atom.
  const indexImage = () => unpackQuarter(textures.index, (v) =>
    [v >> INDEX_BIN_BITS, (v << (32 - INDEX_BIN_BITS)) >> (32 - INDEX_BIN_BITS), 0, 0]);

  // The gradient: (gx, gy, |g|², 0) per pixel.
  const gradientImage = () => unpackQuarter(textures.gradient, (v) => {
    const [high, low] = unpackPair(v);
    return [high, low, high * high + low * low, 0];
  });

  /**
   * Node-list textures of the last frame mapped back to image space (tests, debug views);
   * 'atoms' is (sub-pixel offset x, y, bin or -1, |g|) per pixel, from the node geometry.
   */
  function imageSpace(name) {
    const { width, height } = size;
    const n = last.atomCount;
    const rows = Math.max(1, Math.ceil(n / NODE_WIDTH));
    const read = (tex) => readTexture(gl, tex, 0, 0, NODE_WIDTH, rows);
    const node = read(nodes.tex.nodes);
    // A node code is the address of its state's texel (nodeCode in nodes.glsl): row 2r + slot
    // of node row r, column c.
    const codeNode = (c) => (c >> (NODE_SHIFT + 1)) * NODE_WIDTH + (c & (NODE_WIDTH - 1));
    const pixelCode = (c) => {
      if (c < 0) return -1;
      const i = codeNode(c) * 4;
      return (node[i + 1] * width + node[i]) * 2 + ((c >> NODE_SHIFT) & 1);
    };
    const isA = name === 'scan.a0' || name === 'scan.a1';
    // The scan's state: slot s of row r of nodes is row 2r + s (codeTexel in nodes.glsl).
    const slotRows = (tex, slot) => {
      const both = readTexture(gl, tex, 0, 0, NODE_WIDTH, 2 * rows);
      const out = new Int32Array(NODE_WIDTH * rows * 4);
      const row = NODE_WIDTH * 4;
      for (let r = 0; r < rows; r++) {
        out.set(both.subarray((2 * r + slot) * row, (2 * r + slot + 1) * row), r * row);
      }
      return out;
    };
    let source;
    if (name.startsWith('scan.')) {
      source = slotRows(last.scan.textures[name[5] === 'a' ? 0 : 1], Number(name[6]));
    } else {
      source = read(name === 'atoms' ? nodes.tex.geometry : nodes.tex[name]);
    }
    const out = name === 'atoms' ? new Float32Array(width * height * 4)
      : new Int32Array(width * height * 4);
    const empty = { links: [0, 0, -1, 0], a: [-1, -1, 0, 0],
      atoms: [0, 0, -1, 0] };
    const fill = isA ? empty.a : empty[name];
    if (fill) for (let i = 0; i < width * height; i++) out.set(fill, i * 4);
    for (let i = 0; i < n; i++) {
      const o = (node[i * 4 + 1] * width + node[i * 4]) * 4;
      const v = source.subarray(i * 4, i * 4 + 4);
      if (name === 'links') out.set([v[0], v[1], node[i * 4 + 2], 0], o);
      else if (name === 'atoms') out.set([v[0], v[1], node[i * 4 + 2], v[2]], o);
      else if (isA) out.set([pixelCode(v[0]), pixelCode(v[1]), v[2], v[3]], o);
      else out.set(v, o);
    }
    return out;
  }

  // --- primitives (web/lib/primitives.js) -------------------------------------------------
  // The primitive stage shares this context and reads the final line list where it lies.
  const primitiveStage = await createPrimitiveStage(gl);

  /** The final line list on the GPU (merged when merging is on) and the count's pyramid. */
  function lineList() {
    const planes = opts.mergeGap >= 0 ? output.merged : output.textures;
    return {
      ends: planes[0], shape: planes[1], extra: planes[2], capacity: opts.maxSegments,
      outWidth: OUT_WIDTH, rows: output.rows, pyramid: nodes.pyramid.tex,
      levels: nodes.pyramid.levels, top: nodes.pyramid.top,
    };
  }

  /** Validates a primitive request up front: null when none was asked for. */
  function primitiveRequest(kinds, options) {
    const checked = validatePrimitiveOptions(options); // a bad option throws even without kinds
    if (kinds === null || kinds === undefined) return null;
    return { kinds: validateKinds(kinds), options: checked };
  }

  /** The longest segment of records `segments` (0 when there are none). */
  function longestOf(segments) {
    let longest = 0;
    for (let k = 4; k < segments.length; k += SEGMENT_FIELDS.length) {
      longest = Math.max(longest, segments[k]);
    }
    return longest;
  }

  /**
   * Queues the primitive passes for the current line list, drawing at most `count` entries and
   * `longest` px per segment (bounds: any at or above the true ones give the same result).
   */
  function queuePrimitives(request, width, height, count, longest = null) {
    primitiveStage.run(lineList(), request.kinds, request.options,
      { width, height, count, longest });
  }

  // detectAsync queues the primitives before this frame's list is known, so it bounds their
  // draws by the last frame's list with a margin (video frames change little), and runs them
  // again, exactly, on the rare frame that exceeds the bound.
  let primitiveBound = null; // { count, longest } of the last frame, or null
  // A detectAsync() call with primitives reads the shared line list and primitive textures
  // after its fence. Until it has, later calls wait (detectAsync) or refuse (detect), so that
  // none overwrites them: its promise while it is in flight, else null.
  let primitivesInFlight = null;
  const boundOf = (count, longest) => ({ count: Math.ceil(count * 1.25) + 64, longest: longest + 32 });
  // --- end primitives -----------------------------------------------------------------------

  // detectAsync's body: queue the frame (and its primitives), fence, wait, read back.
  async function queueAndRead(source, request, timeout) {
    prepare();
    const t0 = performance.now();
    const { width, height } = upload(source);
    const read = takeBuffer();
    const maxSegments = opts.maxSegments; // as queued: setOptions may change it meanwhile
    const expectedAtoms = Math.max(expectAtoms, Math.ceil((width * height) / 16));
    const { scan } = runPipeline(false, { buffer: read, expectedAtoms });
    readPlanesInto(read);
    const bound = request && primitiveBound && primitiveBound.size === `${width}x${height}`
      ? primitiveBound : { count: maxSegments, longest: null };
    if (request) queuePrimitives(request, width, height, bound.count, bound.longest); // fenced
    const sync = gl.fenceSync(gl.SYNC_GPU_COMMANDS_COMPLETE, 0);
    gl.flush();
    const frameSize = size;
    const nodeCapacity = nodes.rows * NODE_WIDTH;
    const queued = performance.now();
    try {
      await whenDone(sync, timeout);
    } finally {
      gl.deleteSync(sync);
    }
    const header = new Int32Array(8);
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, read.buffer);
    gl.getBufferSubData(gl.PIXEL_PACK_BUFFER, 0, header);
    const atomTotal = topCount(header, 0);
    const total = topCount(header, 4);
    const count = Math.min(total, maxSegments);
    markBound = Math.ceil(count * 1.25) + 64;
    const planes = [0, 1, 2].map((p) => {
      const plane = new Float32Array(count * 4);
      if (count) {
        gl.getBufferSubData(gl.PIXEL_PACK_BUFFER, HEADER_BYTES + p * read.planeBytes, plane);
      }
      return plane;
    });
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
    if (read.bytes === bufferBytes) freeBuffers.push(read.buffer); else gl.deleteBuffer(read.buffer);
    expectAtoms = Math.max(expectAtoms, atomTotal);
    if (frameSize === size) last = { scan, atomCount: Math.min(atomTotal, nodeCapacity) };
    const segments = interleave(planes, count);
    let found = null;
    if (request) {
      const longest = longestOf(segments);
      if (count > bound.count || (bound.longest !== null && longest > bound.longest)) {
        queuePrimitives(request, width, height, count, longest); // beyond the bound: again
      }
      found = primitiveStage.read(count); // the fence has passed (or this waits, once)
      primitiveBound = { ...boundOf(count, longest), size: `${width}x${height}` };
    }
    const t1 = performance.now();
    return {
      segments, stride: SEGMENT_FIELDS.length, fields: SEGMENT_FIELDS,
      count: segments.length / SEGMENT_FIELDS.length, total, width, height, atoms: atomTotal,
      ...found,
      truncated: atomTotal > nodeCapacity,
      timings: { queue: queued - t0, wait: t1 - queued, total: t1 - t0 },
    };
  }

  const detector = {
    gl,
    get options() { return { ...opts }; },
    /** Changes options live; angleBins and blur recompile the passes, gap rebuilds the tables. */
    setOptions(next) {
      const merged = validateOptions(next, opts);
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
     * node << 7 | bin, -1 where there is no atom; `readStage('index')` unpacks it). `lineSegmentMap` is the segmented scan's result, two RGBA32I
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
      const out = { ...textures };
      if (last) {
        out.lineSegmentMap = { a: last.scan.textures[0], b: last.scan.textures[1] };
        Object.assign(out, nodes.tex);
      }
      if (pyramid) out.pyramid = { ...pyramid.tex, levels: pyramid.levels };
      if (nodes) out.startsPyramid = { ...nodes.pyramid.tex, levels: nodes.pyramid.levels };
      return out;
    },
    info() { return rendererInfo(gl); },

    /** Runs the luminance pass and reads it back: Uint8Array, one byte per pixel, top row first. */
    luminance(source) {
      prepare();
      const { width, height } = upload(source);
      passes.luminance.run(targets.luminance, { u_frame: textures.frame });
      const rgba = readTexture(gl, textures.luminance);
      const out = new Uint8Array(width * height);
      for (let i = 0; i < out.length; i++) out[i] = rgba[i * 4];
      return out;
    },

    /**
     * The line list of one frame (synchronous read-back). `timings.total` covers upload to
     * read-back; with `{profile: true}` each pass is timed (each then waits for the GPU).
     */
    detect(source, { profile = false, primitives = null, primitiveOptions = {} } = {}) {
      const request = primitiveRequest(primitives, primitiveOptions); // primitives: see above
      if (primitivesInFlight) {
        throw new Error('detect(): a detectAsync() call with primitives is still in flight; ' +
          'await it first (its line list and primitive textures are shared)');
      }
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
      const { timings, scan, atomCount, listTotal: total } = run;
      last = { scan, atomCount };
      expectAtoms = Math.max(expectAtoms, atomCount);
      const count = Math.min(total, opts.maxSegments);
      markBound = Math.ceil(count * 1.25) + 64;
      const t2 = performance.now();
      const segments = readSegments(count);
      const t3 = performance.now();
      let found = null; // primitives: see above
      if (request) {
        queuePrimitives(request, width, height, count, longestOf(segments));
        found = primitiveStage.read(count);
        timings.primitives = performance.now() - t3;
      }
      return {
        segments, stride: SEGMENT_FIELDS.length, fields: SEGMENT_FIELDS,
        count: segments.length / SEGMENT_FIELDS.length, total,
        width, height, atoms: atomCount, ...found,
        timings: { ...timings, upload: t1 - t0, pipeline: t2 - t1, readback: t3 - t2,
          total: performance.now() - t0 },
      };
    },

    /**
     * The line list of one frame without stalling: the passes are queued, the compact list is
     * copied into a PIXEL_PACK_BUFFER behind a fence, and the promise resolves when it has
     * arrived (the caller's frame loop goes on meanwhile). Same result as detect(), plus
     * `truncated` when the node list was too small for this frame's atoms (it grows for the
     * next frame; detect() never truncates).
     */
    async detectAsync(source, { timeout = 5000, primitives = null, primitiveOptions = {} } = {}) {
      const request = primitiveRequest(primitives, primitiveOptions); // primitives: see above
      while (primitivesInFlight) await primitivesInFlight;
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
     * as harness/reference.py has them).
     */
    readStage(name) {
      if (!last) throw new Error('readStage: run detect() first');
      if (['links', 'atoms'].includes(name) || name.startsWith('scan.')) {
        return imageSpace(name);
      }
      if (name === 'gradient') return gradientImage();
      if (name === 'index') return indexImage();
      if (!textures[name]) throw new RangeError(`no stage texture "${name}"`);
      return readTexture(gl, textures[name]);
    },

    /** The final line list's textures (and the pyramid holding its length), for primitives. */
    get lineList() { return lineList(); },
    /** The primitive stage's textures of the last frame (lookup maps, lists), for debug views. */
    get primitiveTextures() { return primitiveStage.textures; },

    dispose() {
      primitiveStage.dispose();
      releaseSized();
      releaseNodes();
      freeBuffers.forEach((b) => gl.deleteBuffer(b));
      freeBuffers.length = 0;
      if (tables) {
        deleteTexture(gl, tables.offsets);
        deleteTexture(gl, tables.bins);
      }
      releaseOutput();
      Object.values(passes).forEach((pass) => pass.dispose());
      passes = {};
      tables = output = null;
    },
  };
  prepare();
  return detector;
}
