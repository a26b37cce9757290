// The detector's passes (stages 1–5 of the talk) and the layout constants they are compiled
// with. A pass is a value (gl.js createPass): a name, its shader file, its defines. Pure data:
// scripts/check-shaders.mjs reads the same table to check every variant the loader compiles.

import { createPass, fetchShader } from './gl.js';
import { PYRAMID_DEFINES } from './histopyramid.js';
import { LEAP_JUMPS, MERGE_JUMPS } from './schedules.js';

/** Width of the dense node list texture (node i at (i % NODE_WIDTH, i / NODE_WIDTH)). */
export const NODE_WIDTH = 1024;
/** The index map's entries are node << INDEX_BIN_BITS | bin (see packed.glsl). */
export const INDEX_BIN_BITS = 7;
/** Width of the line list's textures (entry i at (i % OUT_WIDTH, i / OUT_WIDTH)). */
export const OUT_WIDTH = 256;
/** log2 of NODE_WIDTH and OUT_WIDTH: the shaders divide by shifts (nodes.glsl, merge.glsl). */
export const NODE_SHIFT = Math.log2(NODE_WIDTH);
export const OUT_SHIFT = Math.log2(OUT_WIDTH);
/**
 * Pyramid level of the blocks whose atom prefixes "blocks" computes (16×16 pixels); at most 4,
 * the ancestors rank.frag takes a cell's block from.
 */
export const BLOCK_LEVEL = 4;
/** Capacity of merge.reach's list of long absorbers and predecessors (a define: merge.glsl). */
export const LONG_CAP = 256;
/** Direction buckets of merge.reach (a define: merge.glsl), a power of 2. */
export const DIR_BUCKETS = 64;

// The layout constants every pass is compiled with (defines), so JS and GLSL share one value.
export const SHADER_CONSTANTS = Object.freeze({
  NODE_WIDTH, NODE_SHIFT, OUT_SHIFT, DIR_BUCKETS, LONG_CAP, ...PYRAMID_DEFINES,
});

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

/** The passes, in the order of the talk. Each is one file in web/shaders/. */
export const PASSES = [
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

/** Fetches the shader files of PASSES, in its order (with each pass's vertex shader, if any). */
export function fetchPassSources() {
  return Promise.all(PASSES.map(async (pass) => {
    const fragment = await fetchShader(pass.file);
    if (!pass.vertexFile) return fragment;
    return { ...fragment, vertex: { file: pass.vertexFile, ...await fetchShader(pass.vertexFile) } };
  }));
}

/** The HistoPyramid's three passes among the compiled `passes` (histopyramid.js reducePyramid). */
export function pyramidPasses(passes) {
  return { base: passes['pyramid.base'], level: passes.pyramid, top: passes['pyramid.top'] };
}

/**
 * The detector's compiled passes. They are compiled for the angle bins and the gradient kernel
 * (BLUR, see kernels.glsl), so changing either recompiles; `sources` are the fetched files of
 * PASSES, in its order.
 */
export class Programs {
  constructor(gl, sources) {
    this.gl = gl;
    this.sources = sources;
    this.passes = {};
    this.key = null;
  }

  /** Compiles every pass for `angleBins` and `blur` unless they are compiled already. */
  compile(angleBins, blur) {
    const key = `${angleBins}/${blur}`;
    if (this.key === key) return;
    const next = {};
    try {
      PASSES.forEach((pass, i) => {
        next[pass.name] = createPass(this.gl, {
          ...pass, ...this.sources[i],
          defines: { ANGLE_BINS: angleBins, BLUR: blur, ...SHADER_CONSTANTS, ...pass.defines },
        });
      });
    } catch (error) {
      Object.values(next).forEach((p) => p.dispose());
      throw error;
    }
    this.dispose();
    this.passes = next;
    this.key = key;
  }

  dispose() {
    Object.values(this.passes).forEach((p) => p.dispose());
    this.passes = {};
    this.key = null;
  }
}
