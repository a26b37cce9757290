// Primitives from the line segment map (the second half of the GTC 2016 talk): quadrilaterals
// and parallel line pairs, found on the GPU by one thread per line of the compact line list,
// each looking up a map only around its own line — except quads.cross, whose crossings can lie
// anywhere along a line: it loops over the whole list (all pairs, the quads' main cost).
//
//   quads:    primitives.map (start map, points) → quads.next → quads.close → pyramid → quads.out
//             (chains of four, then open chains of three sides closed by a fourth from the
//             third's end to the first's start where the luma shows its edge), and
//             (crossReach > 0) quads.cross → quads.chain → pyramid → quads.out (CROSS_LIST):
//             the chains over crossings, for sides that run past a corner (grid cells)
//   parallel: primitives.map (coverage map, points) → parallel.partner → parallel.mutual →
//             pyramid → parallel.out
//   markers:  the quads (with markerOptions' wider turn range, every chain in side order,
//             no crossings) → markers.js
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
  { name: 'quads.cross', file: '6-primitives/quads_cross.frag' },
  { name: 'quads.chain', file: '6-primitives/quads_chain.frag' },
  { name: 'quads.out.cross', file: '6-primitives/quads_out.frag', defines: { CROSS_LIST: 1 } },
  { name: 'parallel.partner', file: '6-primitives/parallel_partner.frag' },
  { name: 'parallel.mutual', file: '6-primitives/parallel_mutual.frag' },
  { name: 'parallel.out', file: '6-primitives/parallel_out.frag' },
  { name: 'primitives.pyramid', file: 'common/histopyramid/pyramid.frag' },
  { name: 'primitives.pyramid.base', file: 'common/histopyramid/pyramid.frag',
    defines: { PYRAMID_BASE: 1 } }, // level 1, from a bit mask
  { name: 'primitives.pyramid.top', file: 'common/histopyramid/pyramid_top.frag' },
];

const NO_ID = new Int32Array([-1, -1, -1, -1]); // what the lookup maps are cleared to
const CROSS_SLOTS = 8; // quads_cross.frag: crossings kept per segment and sense, 2 per texel
const DUPLICATE = Math.fround(0.25); // harness/primitives.py's DUPLICATE

/**
 * harness/primitives.py's drop_duplicates on read-back quads ({corners: 8 floats}): the first
 * `first` all, each later one unless all its corners lie within DUPLICATE × the shortest side
 * of a quad kept before it, in x and in y, corner m against its corner m + r for one rotation r
 * (float32 as the twin computes it).
 */
function dropDuplicates(quads, first) {
  const f = Math.fround;
  const reach = quads.map(({ corners: c }) => {
    let least = Infinity;
    for (let m = 0; m < 4; m++) {
      const n = (m + 1) % 4;
      const dx = f(c[n * 2] - c[m * 2]);
      const dy = f(c[n * 2 + 1] - c[m * 2 + 1]);
      least = Math.min(least, f(Math.sqrt(f(f(dx * dx) + f(dy * dy)))));
    }
    return f(DUPLICATE * least);
  });
  const kept = quads.slice(0, first).map((_, k) => k);
  for (let q = first; q < quads.length; q++) {
    const near = kept.some((k) => [0, 1, 2, 3].some((r) => quads[q].corners.every((v, m) =>
      Math.abs(f(quads[k].corners[(m + 2 * r) % 8] - v)) <= reach[k])));
    if (!near) kept.push(q);
  }
  return kept.map((k) => quads[k]);
}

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
    const crossPyramid = buildPyramid(gl, 'quads.chain.pyramid', w, list.rows * 2 * CROSS_SLOTS);
    const tex = {
      next: t('quads.next', list.rows, 'rgba32i'),
      cw: t('quads.cw', list.rows, 'rgba32i'),
      ccw: t('quads.ccw', list.rows, 'rgba32i'),
      quads: [t('quads.c01', qRows, 'rgba32f'), t('quads.c23', qRows, 'rgba32f'),
        t('quads.ids', qRows, 'rgba32i'), t('quads.info', qRows, 'rgba32f')],
      partners: t('parallel.partners', list.rows, 'rgba32i'),
      // crossing lists: rows × sense, slots 2c and 2c + 1 in texture c; chains: rows × (sense, slot)
      cross: [0, 1, 2, 3].map((k) => t(`quads.cross${k}`, list.rows * 2, 'rgba32f')),
      chain: t('quads.chain', list.rows * 2 * CROSS_SLOTS, 'rgba32i'),
      crossQuads: [t('quads.cross.c01', qRows, 'rgba32f'), t('quads.cross.c23', qRows, 'rgba32f'),
        t('quads.cross.ids', qRows, 'rgba32i'), t('quads.cross.info', qRows, 'rgba32f')],
      pairs: [t('parallel.ids', pRows, 'rgba32i'), t('parallel.info', pRows, 'rgba32f')],
    };
    listed = {
      key, tex, qRows, pRows, quadPyramid, pairPyramid, crossPyramid,
      targets: {
        next: createTarget(gl, 'quads.next', [tex.next]),
        close: createTarget(gl, 'quads.close', [quadPyramid.base, tex.cw, tex.ccw]),
        quads: createTarget(gl, 'quads.out', tex.quads),
        cross: createTarget(gl, 'quads.cross', tex.cross),
        chain: createTarget(gl, 'quads.chain', [crossPyramid.base, tex.chain]),
        crossQuads: createTarget(gl, 'quads.out.cross', tex.crossQuads),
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
    [tex.next, tex.cw, tex.ccw, tex.partners, ...tex.quads, ...tex.pairs, ...tex.cross,
      tex.chain, ...tex.crossQuads].forEach((t) => deleteTexture(gl, t));
    deleteListPyramid(gl, listed.quadPyramid);
    deleteListPyramid(gl, listed.crossPyramid);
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
  let lastCrossed = false; // whether the last run searched chains over crossings
  let lastMarkers = false; // whether the last run's quads were the marker search's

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
      // chains of three (one side missing from the line list) closed by the luma's edge:
      // the quads request lists them after the chains of four (read), the marker search's
      // decode tells markers from the false quads its wider turn range lets in
      passes['quads.close'].run(listed.targets.close,
        { ...inputs, u_next: tex.next, u_frame: list.frame, u_extra: list.extra },
        { ...ints, u_minSide: opts.minSide,
          u_minAngle: opts.minAngle, u_maxAngle: opts.maxAngle });
      reduce(listed.quadPyramid);
      const p = listed.quadPyramid;
      passes['quads.out'].run(listed.targets.quads, {
        ...inputs, u_base: p.base, u_pyramid: p.tex, u_cw: tex.cw, u_ccw: tex.ccw,
        u_frame: list.frame,
      }, { ...ints, u_levels: p.levels, u_maxQuads: opts.maxQuads });
      lastMarkers = Boolean(markers);
      lastCrossed = !markers && opts.crossReach > 0; // the quads request only, not the markers'
      if (lastCrossed) {
        const rows = { ...ints, u_rows: list.rows, u_minSide: opts.minSide };
        passes['quads.cross'].run(listed.targets.cross, inputs, { ...rows, u_reach: opts.crossReach,
          u_minAngle: opts.minAngle, u_maxAngle: opts.maxAngle });
        const [c0, c1, c2, c3] = tex.cross;
        passes['quads.chain'].run(listed.targets.chain,
          { ...inputs, u_cross0: c0, u_cross1: c1, u_cross2: c2, u_cross3: c3 }, rows);
        reduce(listed.crossPyramid);
        const cp = listed.crossPyramid;
        passes['quads.out.cross'].run(listed.targets.crossQuads, {
          ...inputs, u_base: cp.base, u_pyramid: cp.tex, u_cw: tex.chain, u_ccw: tex.chain,
          u_frame: list.frame,
        }, { ...ints, u_levels: cp.levels, u_maxQuads: opts.maxQuads, u_rows: list.rows });
      }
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
      const entry = (lists) => (q) => {
        const [c01_, c23_, ids_, info_] = lists;
        const corners = new Float32Array(8);
        corners.set(c01_.subarray(q * 4, q * 4 + 4), 0);
        corners.set(c23_.subarray(q * 4, q * 4 + 4), 4);
        const segments = [0, 1, 2, 3].map((m) => {
          const id = ids_[q * 4 + m];
          return id < 0 ? -1 : rank[id]; // -1: an open chain's fourth
        });
        return { corners, segments, sense: info_[q * 4 + 1], score: info_[q * 4] };
      };
      let entries = order.map(entry([c01, c23, ids, info]));
      let total_ = total;
      let first = entries.length; // the quads every later one is checked against
      if (!lastMarkers) { // the quads request: open chains after the chains of four
        const closed = entries.filter((e) => e.segments[3] >= 0);
        first = closed.length;
        entries = dropDuplicates([...closed, ...entries.filter((e) => e.segments[3] < 0)], first);
      }
      if (lastCrossed) { // chains over crossings: after the others, by (side, sense, slot)
        const crossTotal = readTotal(listed.crossPyramid);
        const m = Math.min(crossTotal, opts.maxQuads);
        const ct = listed.targets.crossQuads;
        const lists = [0, 1, 2, 3].map((a) => readRows(ct, a, Math.ceil(m / w), a === 2));
        const [, , cids, cinfo] = lists;
        const corder = [...Array(m).keys()].sort((a, b) =>
          (rank[cids[a * 4]] - rank[cids[b * 4]]) || (cinfo[a * 4 + 1] - cinfo[b * 4 + 1]) ||
          (cinfo[a * 4 + 2] - cinfo[b * 4 + 2]));
        entries = dropDuplicates([...entries, ...corder.map(entry(lists))], first)
          .slice(0, opts.maxQuads);
        total_ += crossTotal;
      }
      const nq = entries.length;
      const quads = { count: nq, total: total_, corners: new Float32Array(nq * 8),
        segments: new Int32Array(nq * 4), sense: new Int32Array(nq), score: new Float32Array(nq) };
      entries.forEach((e, k) => {
        quads.corners.set(e.corners, k * 8);
        quads.segments.set(e.segments, k * 4);
        quads.sense[k] = e.sense;
        quads.score[k] = e.score;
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
        quadPyramid: listed.quadPyramid.tex, crossPyramid: listed.crossPyramid.tex,
        pairPyramid: listed.pairPyramid.tex,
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
