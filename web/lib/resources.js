// A group of GPU resources allocated together and released together: each stage keeps one
// group per thing its resources are sized by (the frame, the node list's capacity, the line
// list's capacity), so a release can never miss what an allocation made.

import { createTarget, createTexture, deleteTarget, deleteTexture } from './gl.js';
import { createPyramid, deletePyramid } from './histopyramid.js';

export class ResourceGroup {
  constructor(gl) {
    this.gl = gl;
    this.releases = [];
  }

  /** A named texture (gl.js createTexture), released with the group. */
  texture(name, width, height, format) {
    const tex = createTexture(this.gl, name, width, height, format);
    this.releases.push(() => deleteTexture(this.gl, tex));
    return tex;
  }

  /** A framebuffer over `textures` (gl.js createTarget), released with the group. */
  target(name, textures) {
    const target = createTarget(this.gl, name, textures);
    this.releases.push(() => deleteTarget(this.gl, target));
    return target;
  }

  /** A HistoPyramid's levels (histopyramid.js createPyramid), released with the group. */
  pyramid(name, width, height) {
    const pyramid = createPyramid(this.gl, name, width, height);
    this.releases.push(() => deletePyramid(this.gl, pyramid));
    return pyramid;
  }

  /** Whether anything is allocated. */
  get allocated() {
    return this.releases.length > 0;
  }

  /** Deletes everything the group allocated (newest first); the group can be reused. */
  release() {
    this.releases.splice(0).reverse().forEach((release) => release());
  }
}
