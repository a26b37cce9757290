// The HistoPyramid's storage and reduction, shared by the detector (atoms, segment starts) and
// the primitive stage (quad and pair lists). Level 0 is a separate r32i bit mask (the base, one
// or two bits per texel); levels 1..L are the mip levels of one rgba32i texture of half the
// power-of-two-padded size, each texel the counts of its four children (see pyramid.frag), so
// a walk reads one texel per level. Each reduction renders a level (the cells over the image
// only) while sampling only the level below (TEXTURE_BASE/MAX_LEVEL, so no feedback loop).
// The traversal, reduction and atlas passes are in ../shaders/common/histopyramid/.
//
// The small top mips (from ATLAS_MIP on) are not reduced one pass each: they lie side by side
// in an atlas to the right of mip 0 (which is that much wider), and one pass (pyramid_top.frag)
// fills them all from mip ATLAS_MIP - 1, each texel summing the block below it. A pass costs
// ≈ 0.15 ms on SwiftShader however small it is; a 640×480 frame's two pyramids had 17 of them.
// Mip m ≥ ATLAS_MIP lives at x = mip 0's width - (S >> (m - 1)), y = 0, in an S >> m square,
// S = 2^(levels - 1) the side of a square mip 0 (pyramidTexel in histopyramid.glsl).

/** The first mip that lies in the atlas (a loader define for the shaders: PYRAMID_DEFINES). */
export const ATLAS_MIP = 4;
export const PYRAMID_DEFINES = Object.freeze({ PYRAMID_ATLAS: ATLAS_MIP });

/**
 * Allocates levels 1..L of the pyramid over a `width`×`height` base: a framebuffer for each of
 * mips 0 .. ATLAS_MIP - 1, and the atlas (a rectangle of mip 0) for the rest.
 */
export function createPyramid(gl, name, width, height) {
  const pw = Math.max(2, 2 ** Math.ceil(Math.log2(width)));
  const ph = Math.max(2, 2 ** Math.ceil(Math.log2(height)));
  const levels = Math.max(Math.log2(pw), Math.log2(ph));
  const side = 2 ** (levels - 1); // a square mip 0 that holds both sides
  const atlasWidth = levels > ATLAS_MIP ? side >> (ATLAS_MIP - 1) : 0;
  const texture = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, texture);
  gl.texStorage2D(gl.TEXTURE_2D, levels, gl.RGBA32I, pw / 2 + atlasWidth, ph / 2);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST_MIPMAP_NEAREST);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
  gl.bindTexture(gl.TEXTURE_2D, null);
  const tex = { name, texture, width: pw / 2 + atlasWidth, height: ph / 2, format: 'rgba32i',
    spec: ['RGBA32I', 'RGBA_INTEGER', 'INT'] };
  const framebuffers = [null];
  for (let l = 1; l <= Math.min(levels, ATLAS_MIP); l++) {
    const fb = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, texture, l - 1);
    // Only the cells over the image are drawn: the rest of the padded level stays 0 (as
    // allocated), which is what the traversal reads there (a third to a half of level 1).
    // A target like createTarget's (gl.js): its texture is the whole pyramid's.
    framebuffers.push({ name: `${name}.level${l}`, framebuffer: fb, textures: [tex],
      width: Math.ceil(width / 2 ** l), height: Math.ceil(height / 2 ** l) });
  }
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  // The atlas: a viewport over mip 0's framebuffer, right of the base cells.
  const atlas = atlasWidth ? { ...framebuffers[1], name: `${name}.atlas`, x: pw / 2, y: 0,
    width: atlasWidth, height: Math.min(ph / 2, side >> ATLAS_MIP) } : null;
  // The top (1×1) texel: its mip and position, for shaders (u_countTop, u_listTop) and reads.
  const top = atlas ? { lod: 0, x: pw / 2 + atlasWidth - 2, y: 0, framebuffer: framebuffers[1] }
    : { lod: levels - 1, x: 0, y: 0, framebuffer: framebuffers[levels] };
  return { tex, framebuffers, atlas, top, levels, paddedWidth: pw, paddedHeight: ph };
}

export function deletePyramid(gl, pyramid) {
  pyramid.framebuffers.slice(1).forEach((f) => gl.deleteFramebuffer(f.framebuffer));
  gl.deleteTexture(pyramid.tex.texture);
}

function setLevelRange(gl, pyramid, base, max) {
  gl.bindTexture(gl.TEXTURE_2D, pyramid.tex.texture);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_BASE_LEVEL, base);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAX_LEVEL, max);
  gl.bindTexture(gl.TEXTURE_2D, null);
}

/**
 * Reduces `base` (the level-0 mask texture) up the pyramid: level 1 with `passes.base`, the
 * levels above with `passes.level` (pyramid.frag compiled for its base, PYRAMID_BASE), then
 * fills the atlas with `passes.top` (pyramid_top.frag); `done(framebuffer)` is called after
 * each (the detector's per-pass profiling). From `first` = 2, level 1 has been drawn already
 * (by a pass that counts without a base mask).
 */
export function reducePyramid(gl, pyramid, passes, base, done = null, first = 1) {
  for (let l = first; l <= Math.min(pyramid.levels, ATLAS_MIP); l++) {
    if (l > 1) setLevelRange(gl, pyramid, l - 2, l - 2);
    (l === 1 ? passes.base : passes.level).run(pyramid.framebuffers[l],
      { u_below: l === 1 ? base : pyramid.tex });
    if (done) done(pyramid.framebuffers[l]);
  }
  if (pyramid.atlas) {
    setLevelRange(gl, pyramid, ATLAS_MIP - 1, ATLAS_MIP - 1);
    passes.top.run(pyramid.atlas, { u_below: pyramid.tex },
      { u_levels: pyramid.levels, u_atlasX: pyramid.atlas.x });
    if (done) done(pyramid.atlas);
  }
  setLevelRange(gl, pyramid, 0, pyramid.levels - 1);
}

/** The count a pyramid's top texel holds (read back as RGBA: the sum of its four children). */
export function topCount(rgba, offset = 0) {
  return rgba[offset] + rgba[offset + 1] + rgba[offset + 2] + rgba[offset + 3];
}

/**
 * Reads the pyramid's top texel (one RGBA int pixel) into `dest`: an Int32Array(4), whose
 * count is then topCount(dest) (this waits for the GPU), or a byte offset into the bound
 * PIXEL_PACK_BUFFER (it does not).
 */
export function readTop(gl, pyramid, dest) {
  const { top } = pyramid;
  gl.bindFramebuffer(gl.FRAMEBUFFER, top.framebuffer.framebuffer);
  gl.readPixels(top.x, top.y, 1, 1, gl.RGBA_INTEGER, gl.INT, dest);
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
}

/** The count of a pyramid, read back through `pixel` (an Int32Array(4)): waits for the GPU. */
export function readTotal(gl, pyramid, pixel) {
  readTop(gl, pyramid, pixel);
  return topCount(pixel);
}

/**
 * `target` carrying the pyramid `p` whose top counts a list's elements, so that a `counted`
 * pass (gl.js) draws only as many rows as the GPU counted (at most `cap` elements, `rowWidth`
 * a row, `rowsPer` target rows each): no pass waits for a count.
 */
export function countedRows(target, { p, cap, rowWidth, rowsPer = 1 }) {
  return { ...target, count: { pyramid: p.tex, top: p.top, cap, rowWidth, rowsPer } };
}
