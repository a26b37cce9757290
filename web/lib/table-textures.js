// The integer tables of tables.js as textures, for the passes of stages 3–5: per layer the
// ordered neighbour offsets (link, scan: the fill-in), per bin its sector boundaries, doubled
// centre vector and layer direction (gather, scan.last, linelist). Rebuilt when angleBins or
// gap change.

import { binVectors, layerOffsets, sectorBoundaries } from './tables.js';
import { ResourceGroup } from './resources.js';

export class TableTextures {
  constructor(gl) {
    this.gl = gl;
    this.group = new ResourceGroup(gl);
    this.offsets = this.bins = null;
    this.offsetCount = 0;
    this.key = null;
  }

  /** Builds the tables for `bins` angle bins and fill-in `gap` unless they are built already. */
  update(bins, gap) {
    const key = `${bins}/${gap}`;
    if (this.key === key) return;
    this.group.release();
    const offsets = layerOffsets(bins, gap);
    const count = offsets[0].length;
    const offsetData = new Int32Array(count * bins * 4);
    offsets.forEach((layer, k) => layer.forEach(([dx, dy], i) => {
      offsetData.set([dx, dy, 0, 0], (k * count + i) * 4);
    }));
    const boundaries = sectorBoundaries(bins);
    const { axes, layers } = binVectors(bins);
    const binData = new Float32Array(bins * 2 * 4);
    for (let j = 0; j < bins; j++) {
      binData.set([boundaries[j][0], boundaries[j][1], axes[j][0], axes[j][1]], j * 4);
      binData.set([layers[j][0], layers[j][1], 0, 0], (bins + j) * 4);
    }
    this.offsets = this.group.texture('tables.offsets', count, bins, 'rgba32i');
    this.upload(this.offsets, offsetData);
    this.bins = this.group.texture('tables.bins', bins, 2, 'rgba32f');
    this.upload(this.bins, binData);
    this.offsetCount = count;
    this.key = key;
  }

  upload(tex, data) {
    const { gl } = this;
    gl.bindTexture(gl.TEXTURE_2D, tex.texture);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, tex.width, tex.height, gl[tex.spec[1]],
      gl[tex.spec[2]], data);
    gl.bindTexture(gl.TEXTURE_2D, null);
  }

  release() {
    this.group.release();
    this.offsets = this.bins = this.key = null;
  }
}
