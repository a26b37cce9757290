// Reading results back from the GPU: the per-pass timer of profiled runs, and the pools of
// PIXEL_PACK_BUFFERs the counts and the line list are copied into (detectAsync reads its own
// behind a fence; detect reads one at once, its one wait for the GPU).

import { ContextLostError } from './gl.js';

/**
 * Bytes before the planes in a read-back buffer, three RGBA int32 texels: the atom total's
 * and the segment total's pyramid tops, and the noise texel (what the frame took).
 */
export const HEADER_BYTES = 48;
/** The noise texel's byte offset in the header. */
export const NOISE_OFFSET = 32;

/**
 * The per-pass timer of a run: with `profile`, `done(name, target)` waits for the GPU (a
 * 1-pixel read of `target`: in Chromium gl.finish() does not wait) and adds the time since
 * the last call to `timings[name]`; without, it does nothing.
 */
export function passTimer(gl, profile) {
  const timings = {};
  if (!profile) return { timings, done() {} };
  const pixel = new Int32Array(4);
  const float = new Float32Array(4);
  let mark = performance.now();
  return {
    timings,
    done(name, target) {
      gl.bindFramebuffer(gl.FRAMEBUFFER, target.framebuffer);
      const tex = target.textures[0];
      if (tex.spec[1].endsWith('_INTEGER')) {
        gl.readPixels(0, 0, 1, 1, gl.RGBA_INTEGER, gl.INT, pixel);
      } else {
        gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.FLOAT, float);
      }
      gl.bindFramebuffer(gl.FRAMEBUFFER, null);
      const now = performance.now();
      timings[name] = (timings[name] || 0) + (now - mark);
      mark = now;
    },
  };
}

/**
 * Read-back buffers: the header, then the three output planes (`planeBytes` each: the whole
 * line list for detectAsync, its first rows for detect). Allocated once per size and reused
 * frame after frame; a buffer taken before the size changed is deleted when given back.
 */
export class ReadbackPool {
  constructor(gl) {
    this.gl = gl;
    this.free = [];
    this.bytes = 0;
  }

  /** A buffer for planes of `planeBytes` each: `{buffer, bytes, planeBytes}`. */
  take(planeBytes) {
    const { gl } = this;
    const bytes = HEADER_BYTES + 3 * planeBytes;
    if (bytes !== this.bytes) {
      this.release();
      this.bytes = bytes;
    }
    let buffer = this.free.pop();
    if (!buffer) {
      buffer = gl.createBuffer();
      gl.bindBuffer(gl.PIXEL_PACK_BUFFER, buffer);
      gl.bufferData(gl.PIXEL_PACK_BUFFER, bytes, gl.STREAM_READ);
      gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
    }
    return { buffer, bytes, planeBytes };
  }

  /** Returns a buffer from take() once its contents are read. */
  give(read) {
    if (read.bytes === this.bytes) this.free.push(read.buffer);
    else this.gl.deleteBuffer(read.buffer);
  }

  /** Deletes the free buffers. */
  release() {
    this.free.forEach((b) => this.gl.deleteBuffer(b));
    this.free.length = 0;
  }
}

/** Resolves once the fence `sync` has passed, polling without blocking the page. */
export function whenDone(gl, sync, timeoutMs) {
  const start = performance.now();
  return new Promise((resolve, reject) => {
    const poll = () => {
      const status = gl.clientWaitSync(sync, 0, 0);
      if (status === gl.ALREADY_SIGNALED || status === gl.CONDITION_SATISFIED) {
        resolve();
      } else if (status === gl.WAIT_FAILED || gl.isContextLost()) {
        reject(gl.isContextLost()
          ? new ContextLostError('detectAsync: the WebGL context was lost during the frame')
          : new Error('detectAsync: the GPU read-back failed (WAIT_FAILED)'));
      } else if (performance.now() - start > timeoutMs) {
        reject(new Error(`detectAsync: the GPU did not finish within ${timeoutMs} ms`));
      } else {
        setTimeout(poll, 1);
      }
    };
    poll();
  });
}
