// Stage 1 of the talk, luminance: the frame's luma. The frame is uploaded into an RGBA8
// texture; the pipeline does not store the luma: gradient.x computes it where it reads the
// frame (luma.glsl, the same integer formula), so the "luminance" pass runs only for
// detector.luminance() (tests, the views) — a full-frame pass less per frame.

import { readTexture } from '../gl.js';
import { ResourceGroup } from '../resources.js';
import { uploadSource } from '../source.js';

export class LuminanceStage {
  constructor(gl) {
    this.gl = gl;
    this.sized = new ResourceGroup(gl); // per frame size
    this.frame = this.luminance = this.target = null;
  }

  /** Allocates the frame and its luma for a `width`×`height` frame. */
  resize(width, height) {
    this.sized.release();
    this.frame = this.sized.texture('frame', width, height, 'rgba8');
    this.luminance = this.sized.texture('luminance', width, height, 'r32f');
    this.target = this.sized.target('luminance', [this.luminance]);
  }

  /** Uploads a frame source (source.js) into the frame texture. */
  upload(source) {
    uploadSource(this.gl, this.frame, source);
  }

  /** Runs the luminance pass and reads it back: one byte per pixel, top row first. */
  read(passes, width, height) {
    passes.luminance.run(this.target, { u_frame: this.frame });
    const rgba = readTexture(this.gl, this.luminance);
    const out = new Uint8Array(width * height);
    for (let i = 0; i < out.length; i++) out[i] = rgba[i * 4];
    return out;
  }

  release() {
    this.sized.release();
    this.frame = this.luminance = this.target = null;
  }
}
