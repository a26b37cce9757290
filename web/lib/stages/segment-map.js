// Stage 3 of the talk, segment-map: the line segment map, one layer per angle bin, each atom
// linked to its successor along its layer, the fill-in bridging `gap` missing atoms. The atoms
// are first compacted into the dense node list, NODE_WIDTH nodes a row, in the order of their
// HistoPyramid (Morton order of their pixels): after this stage every pass runs over atoms only.
// Passes: pyramid (the HistoPyramid over the atom mask), gather (node list: each atom's pixel,
// bin, direction and sub-pixel geometry), blocks and rank (the index map: pixel → node), link
// (successors), corner (the links of nodes at a corner removed: a run ends there).

import { countedRows, readTop, readTotal as readPyramidTotal, reducePyramid } from '../histopyramid.js';
import { BLOCK_LEVEL, NODE_WIDTH, pyramidPasses } from '../passes.js';
import { ResourceGroup } from '../resources.js';

export class SegmentMapStage {
  constructor(gl) {
    this.gl = gl;
    this.sized = new ResourceGroup(gl); // per frame size: the atoms' pyramid, the index map
    this.listed = new ResourceGroup(gl); // per node-list capacity: the node list, the links
    this.pyramid = this.index = this.indexTarget = null;
    this.rows = 0; // rows of the node list (NODE_WIDTH nodes each); 0: none yet
    this.tex = null; // { nodes, geometry, rawLinks, links }
    this.targets = null; // { gather, rawLinks, links }
  }

  /** Allocates the atoms' HistoPyramid, its block prefixes and the index map for a frame size. */
  resize(width, height) {
    this.sized.release();
    const g = this.sized;
    const p = g.pyramid('pyramid', width, height);
    // Per 16×16 block, the atoms before it (see blocks.frag); one texel per block-level cell.
    const blockLevel = Math.min(BLOCK_LEVEL, p.levels);
    const blockTex = g.texture('pyramid.blocks', Math.max(1, p.paddedWidth >> blockLevel),
      Math.max(1, p.paddedHeight >> blockLevel), 'r32i');
    this.pyramid = { ...p, blockLevel, blocks: g.target('pyramid.blocks', [blockTex]) };
    // (node, bin) per pixel, four pixels per texel (rank.frag).
    this.index = g.texture('index', Math.ceil(width / 4), height, 'rgba32i');
    this.indexTarget = g.target('index', [this.index]);
  }

  /** The grid of the pyramid's blocks (the merge's spatial lookup has one texel per block). */
  get blockGrid() {
    const [blockTex] = this.pyramid.blocks.textures;
    return { level: this.pyramid.blockLevel, width: blockTex.width, height: blockTex.height };
  }

  /**
   * Allocates a node list of `rows` rows (the detector grows it: to the next power of two of
   * rows, never shrinking, so steady video allocates nothing per frame).
   */
  resizeNodes(rows) {
    this.listed.release();
    const g = this.listed;
    const t = (name, format) => g.texture(name, NODE_WIDTH, rows, format);
    this.tex = { nodes: t('nodes', 'rgba32i'), geometry: t('nodes.geometry', 'rgba32f'),
      rawLinks: t('links.raw', 'rgba32i'), links: t('links', 'rgba32i') };
    this.targets = {
      gather: g.target('gather', [this.tex.nodes, this.tex.geometry]),
      rawLinks: g.target('links.raw', [this.tex.rawLinks]),
      links: g.target('links', [this.tex.links]),
    };
    this.rows = rows;
  }

  /** Nodes the list holds. */
  get capacity() {
    return this.rows * NODE_WIDTH;
  }

  /**
   * `target` of a pass over the node list, counted by the atoms' pyramid (gl.js `counted`):
   * it draws only the rows that hold atoms. `rowsPer`: target rows per row of nodes (the
   * scan's state holds two, one per slot: codeTexel in nodes.glsl).
   */
  counted(target, rowsPer = 1) {
    return countedRows(target, { p: this.pyramid, cap: this.capacity, rowWidth: NODE_WIDTH,
      rowsPer });
  }

  /** Reduces the atom mask (stage 2) up the HistoPyramid: the atoms' count and prefix sums. */
  compact(passes, mask, timer) {
    reducePyramid(this.gl, this.pyramid, pyramidPasses(passes), mask,
      (target) => timer.done('pyramid', target), 1);
  }

  /** The count of atoms (a 1-pixel read-back through `pixel`: it waits for the GPU). */
  readAtoms(pixel) {
    return readPyramidTotal(this.gl, this.pyramid, pixel);
  }

  /** Queues the count of atoms into the bound PIXEL_PACK_BUFFER at `offset` bytes. */
  queueAtoms(offset) {
    readTop(this.gl, this.pyramid, offset);
  }

  /**
   * The node list (gather), the index map (blocks, rank) and the successors (link, then
   * corner: what the scan reads is `tex.links`, the links with those at corners removed).
   * `gradient`: stage 2's gradient; `tables`: the bins' and layers' tables (tables.js);
   * `noise`: stage 2's noise texture, the frame's threshold² and whether it is clean (gather
   * marks the strong edges for corner: 3× the threshold, 2× on a clean frame).
   */
  run(passes, { gradient, noise, tables, width }, timer) {
    const p = this.pyramid;
    const nt = this.targets;
    const pyramidInputs = { u_pyramid: p.tex };
    passes.gather.run(this.counted(nt.gather),
      { ...pyramidInputs, u_gradient: gradient, u_noise: noise, u_bins: tables.bins },
      { u_levels: p.levels, u_width: width });
    timer.done('gather', nt.gather);
    passes.blocks.run(p.blocks, pyramidInputs,
      { u_levels: p.levels, u_blockLevel: p.blockLevel });
    timer.done('blocks', p.blocks);
    passes.rank.run(this.indexTarget, { ...pyramidInputs, u_nodes: this.tex.nodes,
      u_blockPrefix: p.blocks.textures[0] },
    { u_levels: p.levels, u_capacity: this.capacity, u_blockLevel: p.blockLevel });
    timer.done('rank', this.indexTarget);
    // Fill-in and successors, one predecessor per node.
    passes.link.run(this.counted(nt.rawLinks),
      { u_nodes: this.tex.nodes, u_index: this.index, u_offsets: tables.offsets },
      { u_offsetCount: tables.offsetCount });
    timer.done('link', nt.rawLinks);
    // Runs end at corners: the links of nodes where their layer's run turns are removed.
    passes.corner.run(this.counted(nt.links),
      { u_nodes: this.tex.nodes, u_links: this.tex.rawLinks }, {});
    timer.done('corner', nt.links);
  }

  release() {
    this.sized.release();
    this.listed.release();
    this.pyramid = this.index = this.indexTarget = this.tex = this.targets = null;
    this.rows = 0;
  }
}
