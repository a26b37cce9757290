// Stage 5's merge (the line list "merged"): joins collinear pieces of the line list and
// absorbs double reports. One thread per segment searches only the blocks of pixels near its
// line (the line list is in Morton order of the starts, so each block's segments are one
// range of it), then pointer jumping over the chains (mergeSchedule). Passes: merge.blocks,
// merge.reach.rows, merge.reach, merge.absorb, merge.link, merge.mark, merge.winner,
// merge.init, merge.step, merge.out (which writes the merged list).

import { DIR_BUCKETS, LONG_CAP, OUT_WIDTH } from '../passes.js';
import { ResourceGroup } from '../resources.js';
import { mergeSchedule } from '../schedules.js';

const NO_MARK = new Int32Array(4); // what merge.mark clears its target to

export class MergeStep {
  constructor(gl) {
    this.sized = new ResourceGroup(gl); // per frame size: the per-block lookup
    this.listed = new ResourceGroup(gl); // per line-list capacity
    this.blocks = null; // target: per block, the list range starting there and its longest
    this.m = null; // the per-entry state and its targets
  }

  /** Allocates the per-block lookup over the atoms' pyramid's blocks (`grid`). */
  resize(grid) {
    this.sized.release();
    const g = this.sized;
    // Per block, the longest segment starting there (merge.blocks), for merge.absorb.
    const maxTex = g.texture('merge.blocks.max', grid.width, grid.height, 'r32f');
    // Per block, the range of the line list that starts there (merge.blocks), for the merge.
    const listTex = g.texture('merge.blocks', grid.width, grid.height, 'rg32i');
    this.blocks = g.target('merge.blocks', [listTex, maxTex]);
  }

  /** Allocates the merge's state for a line list of `rows` rows of OUT_WIDTH. */
  resizeList(rows) {
    this.listed.release();
    const g = this.listed;
    const t = (name, format) => g.texture(name, OUT_WIDTH, rows, format);
    const m = {
      absorbed: t('merge.absorbed', 'rgba32i'),
      links: t('merge.links', 'rgba32i'), winners: t('merge.winners', 'rgba32i'),
      marks: t('merge.marks', 'r32i'),
      // merge.reach's two stages write two targets of one size each: per list row, the
      // direction maxima (four buckets a texel) and the count of long ones (column 0); then
      // the maxima (the first DIR_BUCKETS / 4 texels) and the long list.
      dirRows: g.texture('merge.reach.dir.rows', DIR_BUCKETS / 4, rows, 'rgba32f'),
      longRows: g.texture('merge.reach.long.rows', DIR_BUCKETS / 4, rows, 'r32f'),
      dirMax: g.texture('merge.reach.dir', LONG_CAP, 1, 'rgba32f'),
      long: g.texture('merge.reach.long', LONG_CAP, 1, 'rgba32f'),
      a: [t('merge.ping.a', 'rgba32i'), t('merge.pong.a', 'rgba32i')],
      b: [t('merge.ping.b', 'rgba32f'), t('merge.pong.b', 'rgba32f')],
    };
    this.m = {
      ...m,
      absorbedTarget: g.target('merge.absorbed', [m.absorbed]),
      linksTarget: g.target('merge.links', [m.links]),
      winnersTarget: g.target('merge.winners', [m.winners]),
      marksTarget: g.target('merge.marks', [m.marks]),
      reachRowsTarget: g.target('merge.reach.rows', [m.dirRows, m.longRows]),
      reachTarget: g.target('merge.reach', [m.dirMax, m.long]),
      ping: g.target('merge.ping', [m.a[0], m.b[0]]),
      pong: g.target('merge.pong', [m.a[1], m.b[1]]),
    };
  }

  /**
   * Merges the line list `list` (the line-list stage) into `list.mergedTarget`. `marked`: how
   * many entries merge.mark scatters a point for (see LineListStage.run).
   */
  run(passes, list, { blockLevel, width, height, mergeGap, maxSegments, marked },
    timer) {
    const m = this.m;
    const { rows } = list;
    const listRows = (target) => list.counted(target);
    const pyramidInputs = { u_pyramid: list.pyramid.tex };
    const [ends, shape, extra] = list.textures;
    const u = { u_levels: list.pyramid.levels, u_maxSegments: maxSegments,
      u_outWidth: OUT_WIDTH, u_bridge: mergeGap, u_blockLevel: blockLevel,
      u_imageSize: [width, height] };
    // Per block of pixels, the range of the line list starting there: the spatial lookup.
    passes['merge.blocks'].run(this.blocks, { ...pyramidInputs, u_shape: shape,
      u_starts: list.starts }, u);
    timer.done('merge', this.blocks);
    const [blockRanges, blockMax] = this.blocks.textures;
    const lookup = { ...pyramidInputs, u_ends: ends, u_shape: shape,
      u_blocks: blockRanges, u_starts: list.starts };
    // The cones' reach, in two stages: per list row, then over the rows.
    passes['merge.reach.rows'].run(m.reachRowsTarget, lookup, u);
    passes['merge.reach'].run(m.reachTarget, { ...lookup, u_dirRows: m.dirRows,
      u_longRows: m.longRows }, u);
    timer.done('merge', m.reachTarget);
    passes['merge.absorb'].run(listRows(m.absorbedTarget), { ...lookup, u_blockMax: blockMax,
      u_dirMax: m.dirMax, u_long: m.long }, u);
    timer.done('merge', m.absorbedTarget);
    passes['merge.link'].run(listRows(m.linksTarget), { ...lookup, u_absorbed: m.absorbed }, u);
    timer.done('merge', m.linksTarget);
    passes['merge.mark'].run(m.marksTarget, { ...pyramidInputs, u_links: m.links },
      { u_levels: u.u_levels, u_maxSegments: maxSegments, u_size: [OUT_WIDTH, rows] },
      { points: marked, clear: NO_MARK });
    timer.done('merge', m.marksTarget);
    passes['merge.winner'].run(listRows(m.winnersTarget), { ...lookup, u_links: m.links,
      u_marks: m.marks, u_dirMax: m.dirMax, u_long: m.long }, { ...u, u_marked: marked });
    timer.done('merge', m.winnersTarget);
    passes['merge.init'].run(listRows(m.ping), { ...lookup, u_links: m.links,
      u_winners: m.winners, u_absorbed: m.absorbed, u_extra: extra }, u);
    let read = m.ping;
    let write = m.pong;
    // As often as the longest chain the list can hold needs (a pass changes nothing once every
    // chain is covered).
    const schedule = mergeSchedule(maxSegments + 1);
    for (let i = 0; i < schedule.length - 1; i++) {
      passes['merge.step'].run(listRows(write),
        { ...lookup, u_a: read.textures[0], u_b: read.textures[1] }, u);
      [read, write] = [write, read];
    }
    // The last pass of jumps writes the merged list.
    passes['merge.out'].run(listRows(list.mergedTarget), { ...lookup, u_a: read.textures[0],
      u_b: read.textures[1] }, u);
    timer.done('merge', list.mergedTarget);
  }

  release() {
    this.sized.release();
    this.listed.release();
    this.blocks = this.m = null;
  }
}
