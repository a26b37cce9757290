// Primitives from the line segment map (the second half of the GTC 2016 talk): quadrilaterals
// and parallel line pairs, found on the GPU by one thread per line of the compact line list,
// each looking up a map only around its own line — never an all-pairs search.
//
//   quads:    primitives.map (start map, points) → quads.next → quads.close → pyramid → quads.out
//   parallel: primitives.map (coverage map, points) → parallel.partner → parallel.mutual →
//             pyramid → parallel.out
//   markers:  the quads (with markerOptions' wider turn range, and open chains of three
//             sides closed by a fourth from the third's end to the first's start) → markers.js
//
// The stage runs on the detector's GL context after the line list exists; only the compact
// primitive lists are read back. harness/primitives.py applies the same rules in NumPy.

import {
  createPass, createTarget, createTexture, deleteTarget, deleteTexture,
  fetchShader,
} from './gl.js';
import {
  createPyramid, deletePyramid, PYRAMID_DEFINES, readTotal as readPyramidTotal, reducePyramid,
} from './histopyramid.js';
import { createMarkerStage, validateMarkerOptions } from './markers.js';
import { defaultsOf, validateGroup } from './options.js';

export const PRIMITIVE_KINDS = Object.freeze(['quads', 'parallel', 'markers']);

/** Default primitive options (web/lib/options.schema.json holds them with their help). */
export const PRIMITIVE_DEFAULTS = defaultsOf('primitives');

/** Validated copy of `options` over `base`; unknown keys and bad values throw, naming them. */
export function validatePrimitiveOptions(options = {}, base = PRIMITIVE_DEFAULTS) {
  return validateGroup('primitives', options, base);
}

/** The kinds asked for, in a fixed order; an unknown kind throws. */
export function validateKinds(kinds) {
  if (!Array.isArray(kinds)) {
    throw new TypeError(`primitives must be an array of names (${PRIMITIVE_KINDS.join(', ')}), got ${JSON.stringify(kinds)}`);
  }
  for (const kind of kinds) {
    if (!PRIMITIVE_KINDS.includes(kind)) {
      throw new RangeError(`unknown primitive "${kind}" (known: ${PRIMITIVE_KINDS.join(', ')})`);
    }
  }
  return PRIMITIVE_KINDS.filter((k) => kinds.includes(k));
}

// The primitive passes besides the lookup maps' (primitives.map). What each pass reads and
// which uniforms it takes are its shaders' declarations (gl.js reflects them); every pass gets
// the line list (primitives.glsl).
export const PRIMITIVE_PASSES = [
  { name: 'quads.next', file: '6-primitives/quads_next.frag' },
  { name: 'quads.close', file: '6-primitives/quads_close.frag' },
  { name: 'quads.out', file: '6-primitives/quads_out.frag' },
  { name: 'parallel.partner', file: '6-primitives/parallel_partner.frag' },
  { name: 'parallel.mutual', file: '6-primitives/parallel_mutual.frag' },
  { name: 'parallel.out', file: '6-primitives/parallel_out.frag' },
  { name: 'primitives.pyramid', file: 'common/histopyramid/pyramid.frag' },
  { name: 'primitives.pyramid.base', file: 'common/histopyramid/pyramid.frag',
    defines: { PYRAMID_BASE: 1 } }, // level 1, from a bit mask
  { name: 'primitives.pyramid.top', file: 'common/histopyramid/pyramid_top.frag' },
];

const NO_ID = new Int32Array([-1, -1, -1, -1]); // what the lookup maps are cleared to

/** A HistoPyramid over a `width`×`rows` two-bit mask (the base), as the detector builds its own. */
function buildPyramid(gl, name, width, rows) {
  return { ...createPyramid(gl, name, width, rows),
    base: createTexture(gl, `${name}.base`, width, rows, 'r32i') };
}

function deleteListPyramid(gl, p) {
  deletePyramid(gl, p);
  deleteTexture(gl, p.base);
}

/**
 * Creates the primitive stage on a detector's context. Resolves once every pass has compiled.
 * `run(list, kinds, options, size)` queues the passes for the line list `list` (the detector's
 * `lineList`); `read(kinds)` reads the compact lists back (synchronously).
 */
export async function createPrimitiveStage(gl) {
  const [sources, vertex, idFrag, markerStage] = await Promise.all([
    Promise.all(PRIMITIVE_PASSES.map((p) => fetchShader(p.file))),
    fetchShader('6-primitives/primitives_points.vert'),
    fetchShader('6-primitives/primitives_id.frag'),
    createMarkerStage(gl),
  ]);
  const passes = {};
  // Coverage points per sprite: a block of b points spans up to b + 2 px (with the margin).
  const maxPointSize = gl.getParameter(gl.ALIASED_POINT_SIZE_RANGE)[1];
  const coverBlock = maxPointSize >= 11 ? 8 : 1;
  try {
    PRIMITIVE_PASSES.forEach((pass, i) => {
      passes[pass.name] = createPass(gl, { ...pass, ...sources[i],
        defines: { ...PYRAMID_DEFINES, ...pass.defines } });
    });
    // The two lookup maps: points from primitives_points.vert, no vertex buffer.
    passes.map = createPass(gl, { name: 'primitives.map', ...idFrag, vertex,
      defines: { COVER_BLOCK: coverBlock, ...PYRAMID_DEFINES } });
  } catch (error) {
    Object.values(passes).forEach((p) => p.dispose());
    markerStage.dispose();
    throw error;
  }

  let sized = null; // per image size: the two lookup maps
  let listed = null; // per line-list capacity and primitive capacities
  let opts = validatePrimitiveOptions({});
  let shapeTarget = null; // framebuffer over the line list's shape plane (ids → read-back rank)

  function ensureSized(width, height) {
    if (sized && sized.width === width && sized.height === height) return;
    releaseSized();
    const starts = createTexture(gl, 'quads.starts', width, height, 'rgba32i');
    const cover = createTexture(gl, 'parallel.cover', width, height, 'r32i');
    sized = { width, height, starts, cover,
      startsTarget: createTarget(gl, 'quads.starts', [starts]),
      coverTarget: createTarget(gl, 'parallel.cover', [cover]) };
  }

  function releaseSized() {
    if (!sized) return;
    deleteTarget(gl, sized.startsTarget);
    deleteTarget(gl, sized.coverTarget);
    deleteTexture(gl, sized.starts);
    deleteTexture(gl, sized.cover);
    sized = null;
  }

  function ensureListed(list) {
    const key = `${list.outWidth}/${list.rows}/${opts.maxQuads}/${opts.maxParallel}`;
    if (listed && listed.key === key) return;
    releaseListed();
    const w = list.outWidth;
    const t = (name, rows, format) => createTexture(gl, name, w, rows, format);
    const qRows = Math.ceil(opts.maxQuads / w);
    const pRows = Math.ceil(opts.maxParallel / w);
    const quadPyramid = buildPyramid(gl, 'quads.pyramid', w, list.rows);
    const pairPyramid = buildPyramid(gl, 'parallel.pyramid', w, list.rows);
    const tex = {
      next: t('quads.next', list.rows, 'rgba32i'),
      cw: t('quads.cw', list.rows, 'rgba32i'),
      ccw: t('quads.ccw', list.rows, 'rgba32i'),
      quads: [t('quads.c01', qRows, 'rgba32f'), t('quads.c23', qRows, 'rgba32f'),
        t('quads.ids', qRows, 'rgba32i'), t('quads.info', qRows, 'rgba32f')],
      partners: t('parallel.partners', list.rows, 'rgba32i'),
      pairs: [t('parallel.ids', pRows, 'rgba32i'), t('parallel.info', pRows, 'rgba32f')],
    };
    listed = {
      key, tex, qRows, pRows, quadPyramid, pairPyramid,
      targets: {
        next: createTarget(gl, 'quads.next', [tex.next]),
        close: createTarget(gl, 'quads.close', [quadPyramid.base, tex.cw, tex.ccw]),
        quads: createTarget(gl, 'quads.out', tex.quads),
        partners: createTarget(gl, 'parallel.partner', [tex.partners]),
        mutual: createTarget(gl, 'parallel.mutual', [pairPyramid.base]),
        pairs: createTarget(gl, 'parallel.out', tex.pairs),
      },
    };
  }

  function releaseListed() {
    if (!listed) return;
    Object.values(listed.targets).forEach((t) => deleteTarget(gl, t));
    const { tex } = listed;
    [tex.next, tex.cw, tex.ccw, tex.partners, ...tex.quads, ...tex.pairs]
      .forEach((t) => deleteTexture(gl, t));
    deleteListPyramid(gl, listed.quadPyramid);
    deleteListPyramid(gl, listed.pairPyramid);
    listed = null;
  }

  function reduce(p) {
    reducePyramid(gl, p, { base: passes['primitives.pyramid.base'],
      level: passes['primitives.pyramid'], top: passes['primitives.pyramid.top'] }, p.base);
  }


  const pixel = new Int32Array(4);
  const readTotal = (p) => readPyramidTotal(gl, p, pixel);

  function readRows(target, attachment, rows, integer) {
    const out = integer ? new Int32Array(target.width * rows * 4)
      : new Float32Array(target.width * rows * 4);
    if (rows === 0) return out;
    gl.bindFramebuffer(gl.FRAMEBUFFER, target.framebuffer);
    gl.readBuffer(gl.COLOR_ATTACHMENT0 + attachment);
    gl.readPixels(0, 0, target.width, rows, integer ? gl.RGBA_INTEGER : gl.RGBA,
      integer ? gl.INT : gl.FLOAT, out);
    gl.readBuffer(gl.COLOR_ATTACHMENT0);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    return out;
  }

  let lastList = null;
  let lastKinds = [];

  /**
   * Draws lookup map `target`, cleared to -1, as `count` points (primitives_points.vert) once
   * per entry of `draws`: a channel, written alone with u_quadrant set to it (the clear, under
   * the same mask, clears only that channel), or null for all channels at once.
   */
  function drawMap(target, inputs, uniforms, count, draws) {
    for (const channel of draws) {
      if (channel !== null) gl.colorMask(channel === 0, channel === 1, channel === 2, channel === 3);
      passes.map.run(target, inputs,
        { ...uniforms, u_size: [target.width, target.height], u_quadrant: channel ?? 0 },
        { points: count, clear: NO_ID });
    }
    gl.colorMask(true, true, true, true);
  }

  /**
   * Queues the primitive passes for line list `list`; nothing is read back. `count` bounds the
   * entries drawn; `longest` (a bound on the segments' lengths, when the caller knows one)
   * bounds the points drawn per segment into the coverage map, else max(W, H) + 4. Any bounds
   * at or above the true ones give the same result.
   */
  function run(list, kinds, options, { width, height, count = list.capacity, longest = null,
    markerOptions = {} }) {
    opts = validatePrimitiveOptions(options);
    const wanted = validateKinds(kinds);
    const markers = wanted.includes('markers') ? validateMarkerOptions(markerOptions) : null;
    if (markers) { // the marker search's quads: a wider turn range, shorter sides
      opts = validatePrimitiveOptions({ ...opts, minAngle: markers.minAngle,
        maxAngle: markers.maxAngle, minSide: markers.minSide, window: markers.window });
    }
    ensureSized(width, height);
    ensureListed(list);
    lastList = list;
    lastKinds = wanted;
    const tex = listed.tex;
    const inputs = { u_ends: list.ends, u_shape: list.shape, u_listPyramid: list.pyramid };
    const ints = { u_listTop: [list.top.x, list.top.y], u_listLevel: list.top.lod,
      u_maxSegments: list.capacity,
      u_outWidth: list.outWidth, u_outShift: Math.log2(list.outWidth) };
    const n = Math.min(count, list.capacity);
    if (wanted.includes('quads') || markers) {
      drawMap(sized.startsTarget, inputs, { ...ints, u_mode: 0, u_minLength: opts.minSide, u_steps: 1 },
        n, [0, 1, 2, 3]);
      passes['quads.next'].run(listed.targets.next, { ...inputs, u_starts: sized.starts },
        { ...ints, u_window: opts.window, u_minSide: opts.minSide, u_minAngle: opts.minAngle,
          u_maxAngle: opts.maxAngle });
      // the marker search also closes chains of three (one border side missing): the
      // decode tells markers from the false quads that lets in
      passes['quads.close'].run(listed.targets.close,
        { ...inputs, u_next: tex.next, u_frame: list.frame, u_extra: list.extra },
        { ...ints, u_threeSides: markers ? 1 : 0, u_minSide: opts.minSide,
          u_minAngle: opts.minAngle, u_maxAngle: opts.maxAngle });
      reduce(listed.quadPyramid);
      const p = listed.quadPyramid;
      passes['quads.out'].run(listed.targets.quads, {
        ...inputs, u_base: p.base, u_pyramid: p.tex, u_cw: tex.cw, u_ccw: tex.ccw,
        u_frame: list.frame,
      }, { ...ints, u_levels: p.levels, u_maxQuads: opts.maxQuads });
      if (markers) {
        markerStage.run({ c01: tex.quads[0], c23: tex.quads[1], ids: tex.quads[2],
          width: list.outWidth, rows: listed.qRows, capacity: opts.maxQuads }, list.frame, markers);
      }
    }
    if (wanted.includes('parallel')) {
      let points = Math.max(width, height) + 4;
      if (longest !== null) points = Math.min(points, Math.ceil(longest) + 2); // t = 0 … steps
      const blocks = Math.ceil(points / coverBlock); // sprites per segment
      drawMap(sized.coverTarget, inputs, { ...ints, u_mode: 1,
        u_minLength: opts.minParallelLength, u_steps: blocks }, n * blocks, [null]);
      passes['parallel.partner'].run(listed.targets.partners, { ...inputs, u_cover: sized.cover },
        { ...ints, u_minLength: opts.minParallelLength, u_angle: opts.parallelAngle,
          u_minDistance: opts.minDistance, u_maxDistance: opts.maxDistance,
          u_minOverlap: opts.minOverlap });
      passes['parallel.mutual'].run(listed.targets.mutual, { ...inputs, u_partners: tex.partners },
        ints);
      reduce(listed.pairPyramid);
      const p = listed.pairPyramid;
      passes['parallel.out'].run(listed.targets.pairs, {
        ...inputs, u_base: p.base, u_pyramid: p.tex, u_partners: tex.partners,
      }, { ...ints, u_levels: p.levels, u_maxParallel: opts.maxParallel });
    }
  }

  /**
   * The read-back rank of every line-list entry: merged-away pieces (length 0) are dropped
   * from `detect().segments`, so primitive ids are mapped to indices of that array.
   */
  function readRanks(count) {
    if (!shapeTarget || shapeTarget.textures[0] !== lastList.shape) {
      deleteTarget(gl, shapeTarget);
      shapeTarget = createTarget(gl, 'primitives.shape', [lastList.shape]);
    }
    const shape = readRows(shapeTarget, 0, Math.ceil(count / lastList.outWidth), false);
    const rank = new Int32Array(count);
    let kept = 0;
    for (let i = 0; i < count; i++) {
      rank[i] = shape[i * 4] > 0 ? kept : -1;
      if (shape[i * 4] > 0) kept += 1;
    }
    return rank;
  }

  /** Reads the compact lists of the last run() back; `count` is the line list's length. */
  function read(count) {
    const out = {};
    const rank = readRanks(Math.min(count, lastList.capacity));
    const w = lastList.outWidth;
    if (lastKinds.includes('quads') || lastKinds.includes('markers')) {
      const total = readTotal(listed.quadPyramid);
      const n = Math.min(total, opts.maxQuads);
      const rows = Math.ceil(n / w);
      const t = listed.targets.quads;
      const [c01, c23, ids, info] = [0, 1, 2, 3].map((a) => readRows(t, a, rows, a === 2));
      const order = [...Array(n).keys()].sort((a, b) =>
        (rank[ids[a * 4]] - rank[ids[b * 4]]) || (info[a * 4 + 1] - info[b * 4 + 1]));
      const quads = { count: n, total, corners: new Float32Array(n * 8),
        segments: new Int32Array(n * 4), sense: new Int32Array(n), score: new Float32Array(n) };
      order.forEach((q, k) => {
        quads.corners.set(c01.subarray(q * 4, q * 4 + 4), k * 8);
        quads.corners.set(c23.subarray(q * 4, q * 4 + 4), k * 8 + 4);
        for (let m = 0; m < 4; m++) {
          const id = ids[q * 4 + m];
          quads.segments[k * 4 + m] = id < 0 ? -1 : rank[id]; // -1: an open chain's fourth
        }
        quads.sense[k] = info[q * 4 + 1];
        quads.score[k] = info[q * 4];
      });
      if (lastKinds.includes('quads')) out.quads = quads;
      if (lastKinds.includes('markers')) { // quad-list position → reported quad index
        const quadRank = new Int32Array(opts.maxQuads).fill(-1);
        order.forEach((q, k) => { quadRank[q] = k; });
        out.markers = markerStage.read({ count: n, c01, c23, rank: quadRank });
      }
    }
    if (lastKinds.includes('parallel')) {
      const total = readTotal(listed.pairPyramid);
      const n = Math.min(total, opts.maxParallel);
      const rows = Math.ceil(n / w);
      const t = listed.targets.pairs;
      const [ids, info] = [0, 1].map((a) => readRows(t, a, rows, a === 0));
      const order = [...Array(n).keys()].sort((a, b) =>
        (rank[ids[a * 4]] - rank[ids[b * 4]]) || (ids[a * 4 + 3] - ids[b * 4 + 3]));
      const pairs = { count: n, total, segments: new Int32Array(n * 2),
        opposite: new Uint8Array(n), distance: new Float32Array(n),
        overlap: new Float32Array(n), deviation: new Float32Array(n) };
      order.forEach((q, k) => {
        pairs.segments[k * 2] = rank[ids[q * 4]];
        pairs.segments[k * 2 + 1] = rank[ids[q * 4 + 1]];
        pairs.opposite[k] = ids[q * 4 + 2];
        pairs.distance[k] = info[q * 4];
        pairs.overlap[k] = info[q * 4 + 1];
        pairs.deviation[k] = info[q * 4 + 2];
      });
      out.parallel = pairs;
    }
    return out;
  }

  return {
    get options() { return { ...opts }; },
    /** Named textures of the last run, for debug views. */
    get textures() {
      if (!listed || !sized) return {};
      return { starts: sized.starts, cover: sized.cover, ...listed.tex,
        quadPyramid: listed.quadPyramid.tex, pairPyramid: listed.pairPyramid.tex,
        markers: markerStage.textures };
    },
    run,
    read,
    dispose() {
      releaseSized();
      releaseListed();
      deleteTarget(gl, shapeTarget);
      shapeTarget = null;
      Object.values(passes).forEach((p) => p.dispose());
      markerStage.dispose();
    },
  };
}
