// Stage 5 of the talk, line-list: every value ≥ T of the scan preceded by a zero is a segment
// start; the starts are compacted by a HistoPyramid over the node list, and one thread per
// segment fits its line, refines and scores it (linelist.frag), then the merge joins collinear
// pieces (merge.js), and the a-contrario test (nfa.frag) keeps the entries that are unlikely
// by chance and ranks them (score, nfa). Passes: starts (level 1 of the starts' pyramid, from the scan's flags), pyramid,
// linelist, merge.*, nfa. Only this compact list is read back.

import { countedRows, readTop, reducePyramid } from '../histopyramid.js';
import { NODE_WIDTH, OUT_WIDTH, pyramidPasses } from '../passes.js';
import { interleave } from '../records.js';
import { ResourceGroup } from '../resources.js';
import { uniformValue } from '../options.js';
import { MergeStep } from './merge.js';

/** The rectangles pass nfa tries per segment (nfa.frag; NFA_WIDTHS in the twin). */
const NFA_WIDTHS = 3;

/** Bytes of one row of one plane of the line list: OUT_WIDTH RGBA32F texels. */
export const ROW_BYTES = OUT_WIDTH * 16;

export class LineListStage {
  constructor(gl) {
    this.gl = gl;
    this.noded = new ResourceGroup(gl); // per node-list capacity: the starts' pyramid
    this.listed = new ResourceGroup(gl); // per line-list capacity: the list's planes
    this.merge = new MergeStep(gl);
    this.pyramid = null;
    this.capacity = 0; // entries the list holds (maxSegments); 0: none yet
    this.rows = 0;
    this.textures = this.starts = this.merged = this.target = this.mergedTarget = null;
    this.validated = this.validatedTarget = null;
  }

  /**
   * Allocates the starts' HistoPyramid for a node list of `rows` rows. It runs over the node
   * list in node order (the order of the atoms' pyramid: Morton order of their pixels): its
   * base texel c is node mortonKey(c) (histopyramid.glsl), on a square base of at least the
   * node capacity. Its level 1 is drawn from the start flags ("starts"); there is no base
   * texture.
   */
  resizeNodes(rows) {
    this.noded.release();
    const side = 2 ** Math.ceil(Math.log2(NODE_WIDTH * rows) / 2);
    this.pyramid = this.noded.pyramid('starts.pyramid', side, side);
  }

  /** Allocates the merge's per-block lookup for the atoms' pyramid's block `grid`. */
  resize(grid) {
    this.merge.resize(grid);
  }

  /** Allocates a line list of `capacity` entries (maxSegments), and the merge's state. */
  resizeList(capacity) {
    this.listed.release();
    const g = this.listed;
    const rows = Math.ceil(capacity / OUT_WIDTH);
    const t = (name, format) => g.texture(name, OUT_WIDTH, rows, format);
    this.textures = ['ends', 'shape', 'extra'].map((name) => t(`linelist.${name}`, 'rgba32f'));
    this.starts = t('linelist.starts', 'rgba32f'); // start pixels, for the merge's lookup
    this.merged = ['ends', 'shape', 'extra'].map((name) => t(`merged.${name}`, 'rgba32f'));
    this.target = g.target('linelist', [...this.textures, this.starts]);
    this.mergedTarget = g.target('merged', this.merged);
    // The final list: the merged (or, without the merge, the fitted) one after the NFA test.
    this.validated = ['ends', 'shape', 'extra'].map((name) => t(`validated.${name}`, 'rgba32f'));
    this.validatedTarget = g.target('validated', this.validated);
    this.rows = rows;
    this.capacity = capacity;
    this.merge.resizeList(rows);
  }

  /** `target` of a pass over the line list, counted by the starts' pyramid (gl.js `counted`). */
  counted(target) {
    return countedRows(target, { p: this.pyramid, cap: this.capacity, rowWidth: OUT_WIDTH });
  }

  /**
   * The segment starts' pyramid, the line list and (mergeGap ≥ 0) its merge. `segmentMap`:
   * stage 3 (the node list, the atoms' pyramid); `scanState`, `startFlags`: stage 4's result
   * target and start flags; `frame`: stage 1's frame (the contrast is measured in its luma);
   * `marked`: how many entries merge.mark scatters a point for; `noise`: stage 2's noise
   * texture (whether the frame is clean, for the NFA test's gradient bound).
   */
  run(passes, { segmentMap, scanState, startFlags, frame, noise, tables, width, height, marked,
    opts }, timer) {
    const p = this.pyramid;
    const atomsPyramid = segmentMap.pyramid;
    passes.starts.run(p.framebuffers[1], { u_pyramid: atomsPyramid.tex,
      u_flags: startFlags }, { u_levels: atomsPyramid.levels,
      u_nodeCount: segmentMap.capacity });
    timer.done('starts', p.framebuffers[1]);
    // Level 1 is drawn from the flags: no base mask.
    reducePyramid(this.gl, p, pyramidPasses(passes), null, (target) => timer.done('pyramid', target), 2);
    const nodes = segmentMap.tex;
    passes.linelist.run(this.counted(this.target), {
      u_pyramid: p.tex, u_flags: startFlags,
      u_nodes: nodes.nodes, u_geometry: nodes.geometry,
      u_a: scanState.textures[0], u_b: scanState.textures[1],
      u_bins: tables.bins, u_frame: frame,
    }, { u_levels: p.levels, u_maxSegments: opts.maxSegments, u_outWidth: OUT_WIDTH });
    timer.done('linelist', this.target);
    if (opts.mergeGap >= 0) {
      this.merge.run(passes, this, { blockLevel: atomsPyramid.blockLevel, width, height,
        mergeGap: opts.mergeGap, maxSegments: opts.maxSegments,
        marked }, timer);
    }
    this.validate(passes, { frame, noise, width, height, opts }, timer);
  }

  /**
   * Pass nfa: the a-contrario test over the merged list (the fitted one without the merge),
   * into the final list, each kept entry ranked (its score and -log10 NFA written). N_tests = W·H·bins·3 (a candidate per start pixel and layer, three
   * rectangles); p and cos² τ for one bin either side (the twin's nfa_tolerance and
   * nfa_log_tests compute the same float64 values, rounded to float32).
   */
  validate(passes, { frame, noise, width, height, opts }, timer) {
    const [ends, shape, extra] = this.testedPlanes(opts.mergeGap >= 0);
    const bins = opts.angleBins;
    passes.nfa.run(this.counted(this.validatedTarget), {
      u_pyramid: this.pyramid.tex, u_ends: ends, u_shape: shape, u_extra: extra, u_frame: frame,
      u_noise: noise,
    }, { u_levels: this.pyramid.levels, u_maxSegments: opts.maxSegments, u_p: 2 / bins,
      u_cos2: Math.cos((2 * Math.PI) / bins) ** 2,
      u_logTests: Math.log10(width * height * bins * NFA_WIDTHS),
      u_logEpsilon: uniformValue('detector', 'logEpsilon', opts.logEpsilon),
      u_minScore: uniformValue('detector', 'minScore', opts.minScore),
      u_cleanMinScore: uniformValue('detector', 'cleanMinScore', opts.cleanMinScore) });
    timer.done('nfa', this.validatedTarget);
  }

  /** Queues the count of segments into the bound PIXEL_PACK_BUFFER at `offset` bytes. */
  queueCount(offset) {
    readTop(this.gl, this.pyramid, offset);
  }

  /** The target that holds the final line list (after the NFA test). */
  finalTarget() {
    return this.validatedTarget;
  }

  /** The final line list's planes (after the NFA test). */
  finalPlanes() {
    return this.validated;
  }

  /** The planes the NFA test reads: the merged list when merging is on, else the fitted one. */
  testedPlanes(merging) {
    return merging ? this.merged : this.textures;
  }

  /**
   * Reads rows [from, to) of plane p (0 ends, 1 shape, 2 extra) of the final line list through
   * its own multi-target framebuffer, into `dest` (a Float32Array, or a byte offset into the
   * bound PIXEL_PACK_BUFFER).
   */
  readPlane(p, from, to, dest) {
    const { gl } = this;
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.finalTarget().framebuffer);
    gl.readBuffer(gl.COLOR_ATTACHMENT0 + p);
    gl.readPixels(0, from, OUT_WIDTH, to - from, gl.RGBA, gl.FLOAT, dest);
    gl.readBuffer(gl.COLOR_ATTACHMENT0);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  }

  /** The first `count` entries of the final list as records (synchronous read-back). */
  readSegments(count) {
    const rows = Math.ceil(count / OUT_WIDTH);
    if (rows === 0) return new Float32Array(0);
    const planes = [0, 1, 2].map((p) => {
      const plane = new Float32Array(OUT_WIDTH * rows * 4);
      this.readPlane(p, 0, rows, plane);
      return plane;
    });
    return interleave(planes, count);
  }

  /**
   * Queues rows [from, to) of the final list into the bound PIXEL_PACK_BUFFER at `offset`,
   * plane after plane (ROW_BYTES a row); returns the offset after them.
   */
  queuePlanes(offset, from, to) {
    const planeBytes = (to - from) * ROW_BYTES;
    for (let p = 0; p < 3; p++) this.readPlane(p, from, to, offset + p * planeBytes);
    return offset + 3 * planeBytes;
  }

  release() {
    this.noded.release();
    this.listed.release();
    this.merge.release();
    this.pyramid = this.textures = this.starts = this.merged = null;
    this.target = this.mergedTarget = this.validated = this.validatedTarget = null;
    this.capacity = this.rows = 0;
  }
}
