// The detector's passes (stages 1–5 of the talk), the layout constants they are compiled with,
// and their compiled programs. A pass is a value (gl.js createPass): a name, its shader file
// (a path under web/shaders/), its defines. The table is plain data: scripts/check-shaders.mjs
// reads it to check every variant the loader compiles.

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

/**
 * The passes, in the order of the talk: a name, its shader file, and where one file is
 * compiled more than once, the define that makes each variant (scripts/check-shaders.mjs
 * checks each). What a pass reads and which uniforms it takes are its shaders' declarations
 * (gl.js reflects them). `counted`: drawn over as many rows as a HistoPyramid counts (gl.js).
 */
export const PASSES = [
  // 1 luminance (only for detector.luminance(): gradient.x computes the luma it reads)
  { name: 'luminance', file: '1-luminance/luminance.frag' },
  // 2 atoms
  { name: 'gradient.x', file: '2-atoms/gradient_x.frag' },
  { name: 'gradient.y', file: '2-atoms/gradient_y.frag' },
  // The frame's noise (clean or not), which picks the atoms' and the NFA test's thresholds.
  { name: 'noise.tiles', file: '2-atoms/noise_tiles.frag' },
  { name: 'noise', file: '2-atoms/noise.frag' },
  { name: 'atoms', file: '2-atoms/atoms.frag' },
  // The HistoPyramid (stages 3 and 5): levels 2.. from the level below; level 1 of the atoms'
  // pyramid from their mask of four pixels a texel (atoms.frag); the small top levels at once.
  { name: 'pyramid', file: 'common/histopyramid/pyramid.frag' },
  { name: 'pyramid.base', file: 'common/histopyramid/pyramid.frag',
    defines: { PYRAMID_BASE: 2 } },
  { name: 'pyramid.top', file: 'common/histopyramid/pyramid_top.frag' },
  // 3 segment-map
  { name: 'gather', file: '3-segment-map/gather.frag', counted: true },
  { name: 'blocks', file: '3-segment-map/blocks.frag' },
  { name: 'rank', file: '3-segment-map/rank.frag' },
  { name: 'link', file: '3-segment-map/link.frag', counted: true },
  { name: 'corner', file: '3-segment-map/corner.frag', counted: true },
  // 4 scan: two jumps a pass, or LEAP_JUMPS (jumpSchedule): scan_step.frag compiled twice.
  { name: 'scan.init', file: '4-scan/scan_init.frag', counted: true },
  { name: 'scan.step', file: '4-scan/scan_step.frag', counted: true, defines: { JUMPS: 2 } },
  { name: 'scan.leap', file: '4-scan/scan_step.frag', counted: true,
    defines: { JUMPS: LEAP_JUMPS } },
  { name: 'scan.last', file: '4-scan/scan_last.frag', counted: true,
    defines: { JUMPS: LEAP_JUMPS } },
  // 5 line-list
  { name: 'starts', file: '5-line-list/starts.frag' },
  { name: 'linelist', file: '5-line-list/linelist.frag', counted: true },
  // 5 line-list: the merge (stages/merge.js). merge.reach.rows and merge.reach are the two
  // stages of merge_reach.frag (REACH_STAGE 0, 1): one program each, as SwiftShader would run
  // both stages' arithmetic in one. merge.step and merge.out make MERGE_JUMPS jumps
  // (mergeSchedule); merge.out is the last pass, which writes the merged list. The counted
  // ones run over the line list's rows only, as many as its pyramid counts.
  { name: 'merge.blocks', file: '5-line-list/merge/merge_blocks.frag' },
  { name: 'merge.reach.rows', file: '5-line-list/merge/merge_reach.frag',
    defines: { REACH_STAGE: 0 } },
  { name: 'merge.reach', file: '5-line-list/merge/merge_reach.frag',
    defines: { REACH_STAGE: 1 } },
  { name: 'merge.absorb', file: '5-line-list/merge/merge_absorb.frag', counted: true },
  { name: 'merge.link', file: '5-line-list/merge/merge_link.frag', counted: true },
  // merge.mark scatters points (merge_mark.vert): a mark at each segment's successor.
  { name: 'merge.mark', file: '5-line-list/merge/merge_mark.frag',
    vertexFile: '5-line-list/merge/merge_mark.vert' },
  { name: 'merge.winner', file: '5-line-list/merge/merge_winner.frag', counted: true },
  { name: 'merge.init', file: '5-line-list/merge/merge_init.frag', counted: true },
  { name: 'merge.step', file: '5-line-list/merge/merge_step.frag', counted: true,
    defines: { JUMPS: MERGE_JUMPS } },
  { name: 'merge.out', file: '5-line-list/merge/merge_out.frag', counted: true,
    defines: { JUMPS: MERGE_JUMPS } },
  // 5 line-list: the a-contrario test over the final list (stages/line-list.js validate).
  { name: 'nfa', file: '5-line-list/nfa.frag', counted: true },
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
