// Stage 2 of the talk, atoms: line hypotheses at every pixel and angle bin. A line atom is a
// pixel where the gradient is strong (|g| ≥ threshold) and turns neither way along the line
// in its bin: no edge along, an edge across (atom.glsl). Passes: noise.tiles and noise, the
// frame's threshold (cleanThreshold on a clean frame, σ ≲ 1.2, where the NFA test of stage 5
// takes a lower gradient bound too; faintThreshold on a quiet frame, its noise σ at most about
// 5.4 grey levels; threshold on a noisier one) and whether its edges are sharp (`blur` 3
// takes the 5×5 kernel on a sharp or clean frame, else the 9×9 on a noisy one, else the 7×7);
// gradient.x and gradient.y (the separable gradient kernel, kernels.glsl; luma from luma.glsl); then atoms,
// which writes the atom mask: four pixels per texel, the base of the HistoPyramid that compacts
// the atoms into the node list (stage 3).

import { uniformValue } from '../options.js';
import { ResourceGroup } from '../resources.js';

/** The noise estimate's sampled 2×2 blocks lie every NOISE_STEP px (noise_tiles.frag). */
export const NOISE_STEP = 4;
/** …in a NOISE_TILES × NOISE_TILES grid of tiles, one fragment each (noise.frag sums them). */
export const NOISE_TILES = 16;
/** The edge-width samples lie every EDGE_STEP px, the first at EDGE_STEP / 2 (noise_tiles.frag). */
export const EDGE_STEP = 16;
/** `blur` 3: the kernel follows the frame's edge width and noise (kernels.glsl, noise.frag). */
export const BLUR_PER_FRAME = 3;
/** The gradient kernels' widths (kernels.glsl's KERNEL_0 … 3; `blur` 0–2 name the first three). */
export const KERNEL_WIDTHS = [3, 5, 7, 9];

/**
 * What a frame took, from the noise texel (AtomsStage.queueNoise) and the settings that
 * AtomsStage.run returned for it: `kernel`, the gradient kernel's width (3, 5, 7 or 9: `blur`
 * 3's choice is the texel's z), and `threshold`, the atom threshold: the option whose
 * threshold² the texel holds (threshold, faintThreshold, cleanThreshold; options with equal
 * squares are one value).
 */
export function frameTaken(texel, taken) {
  const blur = taken.blur === BLUR_PER_FRAME ? texel[2] : taken.blur;
  const option = ['threshold', 'faintThreshold', 'cleanThreshold']
    .find((name) => texel[0] === taken.squares[name]) ?? 'threshold';
  return { kernel: KERNEL_WIDTHS[blur], threshold: taken[option] };
}

export class AtomsStage {
  constructor(gl) {
    this.gl = gl;
    this.sized = new ResourceGroup(gl); // per frame size
    this.half = this.gradient = this.mask = this.targets = null;
    this.tiles = this.noise = null;
  }

  /** Allocates the gradient's two halves and the atom mask (four pixels per texel, packed.glsl). */
  resize(width, height) {
    this.sized.release();
    const g = this.sized;
    const quarter = (name) => g.texture(name, Math.ceil(width / 4), height, 'rgba32i');
    this.half = quarter('gradient.half');
    this.gradient = quarter('gradient');
    this.mask = g.texture('pyramid.base', Math.ceil(width / 4), height, 'r32i');
    this.tiles = g.texture('noise.tiles', NOISE_TILES, NOISE_TILES, 'rgba32i');
    this.noise = g.texture('noise', 1, 1, 'rgba32i');
    this.targets = {
      half: g.target('gradient.half', [this.half]),
      gradient: g.target('gradient', [this.gradient]),
      tiles: g.target('noise.tiles', [this.tiles]),
      noise: g.target('noise', [this.noise]),
      atoms: g.target('atoms', [this.mask]),
    };
  }

  /**
   * The frame's threshold, whether it is clean and whether it is sharp; the gradient, once;
   * the line atoms and their mask. `frame`: stage 1's frame texture. Returns the settings
   * that frameTaken() reads the noise texel against.
   */
  run(passes, frame, { threshold, faintThreshold, cleanThreshold, blur, width, height }, timer) {
    const t = this.targets;
    // The 2×2 blocks every NOISE_STEP pixels (top-left pixel at most W - 2, H - 2), in a
    // NOISE_TILES² grid of tiles (noise_tiles.frag; the twin's noise_counts); the edge-width
    // samples at EDGE_STEP / 2 + EDGE_STEP·i, at most W - 1, H - 1 (edge_width_counts).
    const blocks = [width, height].map((n) => Math.max(Math.floor((n - 2) / NOISE_STEP) + 1, 0));
    const samples = [width, height].map((n) =>
      Math.max(Math.floor((n - 1 - EDGE_STEP / 2) / EDGE_STEP) + 1, 0));
    // ceil((16·threshold)²), the schema's transform: atoms.frag compares the integer |g|² with
    // it exactly (the kernels' gain is 16 × the Sobel unit); noise.frag picks one of the two.
    const threshold2 = uniformValue('detector', 'threshold', threshold);
    const faintThreshold2 = uniformValue('detector', 'faintThreshold', faintThreshold);
    const cleanThreshold2 = uniformValue('detector', 'cleanThreshold', cleanThreshold);
    // The blocks are counted on every frame: the clean bound picks the kernel and the corner
    // cut's finer turn (corner.frag), the quiet bound the threshold. The edge-width samples
    // are left empty where the kernel is fixed (nothing reads the sharp count then).
    const perFrame = blur === BLUR_PER_FRAME;
    const sampled = perFrame ? samples : [0, 0];
    passes['noise.tiles'].run(t.tiles, { u_frame: frame }, {
      u_blocks: blocks, u_tile: blocks.map((n) => Math.ceil(n / NOISE_TILES)),
      u_samples: sampled, u_sampleTile: sampled.map((n) => Math.ceil(n / NOISE_TILES)),
    });
    timer.done('noise.tiles', t.tiles);
    passes.noise.run(t.noise, { u_tiles: this.tiles }, { u_total: blocks[0] * blocks[1],
      u_threshold2: threshold2, u_faintThreshold2: faintThreshold2,
      u_cleanThreshold2: cleanThreshold2 });
    timer.done('noise', t.noise);
    passes['gradient.x'].run(t.half, { u_frame: frame, u_noise: this.noise });
    timer.done('gradient.x', t.half);
    passes['gradient.y'].run(t.gradient, { u_half: this.half, u_noise: this.noise });
    timer.done('gradient.y', t.gradient);
    passes.atoms.run(t.atoms, { u_gradient: this.gradient, u_noise: this.noise },
      { u_width: width });
    timer.done('atoms', t.atoms);
    return { blur, threshold, faintThreshold, cleanThreshold, squares: {
      threshold: threshold2, faintThreshold: faintThreshold2, cleanThreshold: cleanThreshold2 } };
  }

  /**
   * Queues a copy of the noise texel (the threshold² taken, clean, the kernel taken, 1–3) to
   * byte `offset` of the bound PIXEL_PACK_BUFFER; it does not wait.
   */
  queueNoise(offset) {
    const { gl } = this;
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.targets.noise.framebuffer);
    gl.readPixels(0, 0, 1, 1, gl.RGBA_INTEGER, gl.INT, offset);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  }

  release() {
    this.sized.release();
    this.half = this.gradient = this.mask = this.targets = null;
    this.tiles = this.noise = null;
  }
}
