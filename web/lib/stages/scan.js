// Stage 4 of the talk, scan: the segmented scan over the line segment map, turning runs of
// atoms into lengths (… 0 5 4 3 2 1 0 …) by pointer jumping. Each node and slot (slot 0:
// layer = bin; slot 1: layer = bin - 1) holds the run from it to its segment's end: next code,
// last node, atom count, and the run's moments (for the line fit). Passes: scan.init (one
// predecessor per node: a successor is kept only where this node is its one predecessor),
// scan.step / scan.leap (2 or LEAP_JUMPS jumps, scanSchedule), scan.last (the last pass,
// which also flags the segment starts for stage 5).

import { uniformValue } from '../options.js';
import { NODE_WIDTH } from '../passes.js';
import { ResourceGroup } from '../resources.js';
import { scanSchedule } from '../schedules.js';

export class ScanStage {
  constructor(gl) {
    this.listed = new ResourceGroup(gl); // per node-list capacity
    this.startFlags = this.targets = null;
  }

  /** Allocates the scan's ping-pong state for a node list of `rows` rows. */
  resizeNodes(rows) {
    this.listed.release();
    const g = this.listed;
    // The scan's state, one texel per node and slot (codeTexel in nodes.glsl): two rows per
    // row of nodes.
    const scanSet = (tag) => ['a', 'b'].map((n) => g.texture(`scan.${tag}.${n}`,
      NODE_WIDTH, 2 * rows, 'rgba32i'));
    const ping = scanSet('ping');
    const pong = scanSet('pong');
    // Per node code, whether it starts a segment: the third target of the scan's last pass.
    this.startFlags = g.texture('starts.flags', NODE_WIDTH, 2 * rows, 'r32i');
    this.targets = {
      ping: g.target('scan.ping', ping),
      pong: g.target('scan.pong', pong),
      pingLast: g.target('scan.ping.last', [...ping, this.startFlags]),
      pongLast: g.target('scan.pong.last', [...pong, this.startFlags]),
    };
  }

  /**
   * The segmented scan of `segmentMap`'s node list (stage 3); returns the target holding its
   * result (textures a, b: the lineSegmentMap).
   */
  run(passes, segmentMap, { tables, width, height, minLength }, timer) {
    const nt = this.targets;
    const nodes = segmentMap.tex;
    const codeRows = (target) => segmentMap.counted(target, 2);
    const linkInputs = { u_nodes: nodes.nodes, u_index: segmentMap.index,
      u_offsets: tables.offsets, u_links: nodes.links };
    passes['scan.init'].run(codeRows(nt.ping), { ...linkInputs, u_geometry: nodes.geometry });
    timer.done('scan.init', nt.ping);
    let read = nt.ping;
    let write = nt.pong;
    const schedule = scanSchedule(width, height);
    schedule.forEach((jumps, i) => {
      const [a, b] = read.textures;
      if (i < schedule.length - 1) {
        passes[jumps === 2 ? 'scan.step' : 'scan.leap'].run(codeRows(write),
          { u_a: a, u_b: b });
        timer.done('scan.step', write);
      } else {
        // The last pass also flags the segment starts (the third target).
        write = write === nt.ping ? nt.pingLast : nt.pongLast;
        passes['scan.last'].run(codeRows(write),
          { ...linkInputs, u_bins: tables.bins, u_a: a, u_b: b },
          { u_minLength2: uniformValue('detector', 'minLength', minLength), // (minLength − 1)²
            u_offsetCount: tables.offsetCount });
        timer.done('scan.last', write);
      }
      [read, write] = [write, read];
    });
    return read;
  }

  release() {
    this.listed.release();
    this.startFlags = this.targets = null;
  }
}
