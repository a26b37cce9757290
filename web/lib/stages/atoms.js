// Stage 2 of the talk, atoms: line hypotheses at every pixel and angle bin. A line atom is a
// pixel where the gradient is strong (|g| ≥ threshold) and turns neither way along the line
// in its bin: no edge along, an edge across (atom.glsl). Passes: gradient.x and gradient.y
// (the separable gradient kernel, kernels.glsl; luma from luma.glsl), then atoms, which writes
// the atom mask: four pixels per texel, the base of the HistoPyramid that compacts the atoms
// into the node list (stage 3).

import { uniformValue } from '../options.js';
import { ResourceGroup } from '../resources.js';

export class AtomsStage {
  constructor(gl) {
    this.sized = new ResourceGroup(gl); // per frame size
    this.half = this.gradient = this.mask = this.targets = null;
  }

  /** Allocates the gradient's two halves and the atom mask (four pixels per texel, packed.glsl). */
  resize(width, height) {
    this.sized.release();
    const g = this.sized;
    const quarter = (name) => g.texture(name, Math.ceil(width / 4), height, 'rgba32i');
    this.half = quarter('gradient.half');
    this.gradient = quarter('gradient');
    this.mask = g.texture('pyramid.base', Math.ceil(width / 4), height, 'r32i');
    this.targets = {
      half: g.target('gradient.half', [this.half]),
      gradient: g.target('gradient', [this.gradient]),
      atoms: g.target('atoms', [this.mask]),
    };
  }

  /** The gradient, once; the line atoms and their mask. `frame`: stage 1's frame texture. */
  run(passes, frame, { threshold, width }, timer) {
    const t = this.targets;
    passes['gradient.x'].run(t.half, { u_frame: frame });
    timer.done('gradient.x', t.half);
    passes['gradient.y'].run(t.gradient, { u_half: this.half });
    timer.done('gradient.y', t.gradient);
    // ceil((16·threshold)²), the schema's transform: atoms.frag compares the integer |g|² with
    // it exactly (the kernels' gain is 16 × the Sobel unit).
    passes.atoms.run(t.atoms, { u_gradient: this.gradient },
      { u_threshold2: uniformValue('detector', 'threshold', threshold), u_width: width });
    timer.done('atoms', t.atoms);
  }

  release() {
    this.sized.release();
    this.half = this.gradient = this.mask = this.targets = null;
  }
}
