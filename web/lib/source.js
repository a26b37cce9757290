// Frame sources: everything `detect(source)` accepts, and how each one reaches a texture.

/**
 * Width and height of a frame source, or a TypeError naming what was passed.
 * Accepted: HTMLVideoElement, HTMLImageElement, HTMLCanvasElement, OffscreenCanvas, ImageBitmap,
 * VideoFrame, ImageData, and `{data: Uint8Array | Uint8ClampedArray, width, height}` (RGBA, or
 * one byte per pixel with `channels: 1`).
 */
export function sourceSize(source) {
  if (source === null || typeof source !== 'object') {
    throw new TypeError(`detect: expected an image, video, canvas, ImageBitmap, ImageData or ` +
      `{data, width, height}, got ${source === null ? 'null' : typeof source}`);
  }
  if (typeof HTMLVideoElement !== 'undefined' && source instanceof HTMLVideoElement) {
    if (source.readyState < 2 || source.videoWidth === 0) {
      throw new Error('detect: the video has no frame yet (wait for "loadeddata" or ' +
        'requestVideoFrameCallback)');
    }
    return { width: source.videoWidth, height: source.videoHeight };
  }
  if (typeof HTMLImageElement !== 'undefined' && source instanceof HTMLImageElement) {
    if (!source.complete || source.naturalWidth === 0) {
      throw new Error(`detect: the image ${source.currentSrc || source.src || ''} is not ` +
        'loaded (or failed to decode)');
    }
    return { width: source.naturalWidth, height: source.naturalHeight };
  }
  if (typeof VideoFrame !== 'undefined' && source instanceof VideoFrame) {
    return { width: source.displayWidth, height: source.displayHeight };
  }
  if (ArrayBuffer.isView(source.data)) {
    const { width, height } = source;
    if (!Number.isInteger(width) || !Number.isInteger(height) || width < 1 || height < 1) {
      throw new RangeError(`detect: width and height must be positive integers, got ` +
        `${width}×${height}`);
    }
    const channels = source.channels ?? 4;
    if (channels !== 1 && channels !== 4) {
      throw new RangeError(`detect: channels must be 1 or 4, got ${channels}`);
    }
    if (source.data.length !== width * height * channels) {
      throw new RangeError(`detect: data has ${source.data.length} bytes, expected ` +
        `${width}×${height}×${channels} = ${width * height * channels}`);
    }
    return { width, height };
  }
  if (typeof source.width === 'number' && typeof source.height === 'number') {
    return { width: source.width, height: source.height };
  }
  throw new TypeError('detect: unsupported source (expected an image, video, canvas, ' +
    'ImageBitmap, ImageData or {data, width, height})');
}

/** Uploads a source into an RGBA8 texture of the source's size (the texture is re-specified). */
export function uploadSource(gl, texture, source) {
  gl.bindTexture(gl.TEXTURE_2D, texture.texture);
  gl.pixelStorei(gl.UNPACK_FLIP_Y_WEBGL, false);
  gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
  gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
  gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
  if (ArrayBuffer.isView(source.data) && !(typeof ImageData !== 'undefined' &&
      source instanceof ImageData)) {
    let data = source.data;
    if ((source.channels ?? 4) === 1) {
      // Gray bytes: replicate into RGBA so the luminance pass returns them unchanged.
      const rgba = new Uint8Array(source.width * source.height * 4);
      for (let i = 0, j = 0; i < data.length; i++, j += 4) {
        rgba[j] = rgba[j + 1] = rgba[j + 2] = data[i];
        rgba[j + 3] = 255;
      }
      data = rgba;
    } else if (!(data instanceof Uint8Array)) {
      data = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    }
    gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, source.width, source.height, gl.RGBA,
      gl.UNSIGNED_BYTE, data);
  } else {
    gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, gl.RGBA, gl.UNSIGNED_BYTE, source);
  }
  gl.bindTexture(gl.TEXTURE_2D, null);
}
