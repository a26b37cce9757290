// Debug views of the Line Segment Maps pipeline: each stage drawn straight from the detector's
// GPU textures into its canvas, with no read-back (js-aruco2 keeps its stages public so one
// page can draw each; so do we). One pass per view, one shader file each (web/shaders/views/).
//
//   const views = await createStageViews(detector);
//   await detector.detectAsync(video);
//   views.draw('lineSegmentMap', { layer: 3 }); // into detector.gl.canvas, sized to the frame
//
// Views: 'frame' (the uploaded frame), 'luminance', 'atoms' (the line atoms, coloured by angle
// bin), 'lineSegmentMap' (one layer: the run length from each atom to its segment's end),
// 'pyramid' (a level of the atoms' HistoPyramid).

import { createPass, fetchShader } from './gl.js';
import { PYRAMID_DEFINES } from './histopyramid.js';
import { NODE_WIDTH } from './linemaps.js';

/**
 * The views, in the order of the pipeline: the detector textures each one reads (`needs`, bound
 * as u_<name>: the scan's lineSegmentMap as u_a, its `a` texture) and the draw options it uses
 * (`uses`, as uniforms; every view also takes u_size). One shader file each, in shaders/views/.
 */
export const VIEWS = Object.freeze({
  frame: { file: 'views/view_frame.frag', label: 'Frame', needs: ['frame'], uses: [] },
  luminance: {
    file: 'views/view_luminance.frag', label: 'Luminance', needs: ['frame'], uses: [],
  },
  atoms: {
    file: 'views/view_atoms.frag', label: 'Line atoms', needs: ['frame', 'index', 'geometry'],
    uses: ['u_bins'],
  },
  lineSegmentMap: {
    file: 'views/view_segment_map.frag', label: 'Line segment map (one layer)',
    needs: ['frame', 'index', 'lineSegmentMap'], uses: ['u_bins', 'u_layer', 'u_scale'],
  },
  pyramid: {
    file: 'views/view_pyramid.frag', label: 'HistoPyramid level', needs: ['frame', 'pyramid'],
    uses: ['u_level', 'u_levels'],
  },
});

/**
 * Compiles the view passes on the detector's context. `draw(name, {layer, level, scale})` draws
 * the view of the last frame the detector ran into `detector.gl.canvas` (resized to the frame)
 * and returns `{width, height}`. Throws a readable error when the detector has no such texture.
 */
export async function createStageViews(detector) {
  const { gl } = detector;
  const names = Object.keys(VIEWS);
  const sources = await Promise.all(names.map((name) => fetchShader(VIEWS[name].file)));
  const passes = {};
  names.forEach((name, i) => {
    passes[name] = createPass(gl, {
      name: `view.${name}`, ...sources[i], defines: { NODE_WIDTH, ...PYRAMID_DEFINES },
    });
  });

  function inputsFor(name, textures) {
    const missing = VIEWS[name].needs.filter((need) => !textures[need]);
    if (missing.length) {
      throw new Error(`view "${name}": the detector has no ${missing.join(', ')} texture yet ` +
        '(run a frame first)');
    }
    return Object.fromEntries(VIEWS[name].needs.map((need) => (need === 'lineSegmentMap'
      ? ['u_a', textures.lineSegmentMap.a] : [`u_${need}`, textures[need]])));
  }

  return {
    views: names,
    /** The HistoPyramid's levels (0 = base mask … top = 1×1), or 0 before the first frame. */
    get levels() {
      const { pyramid } = detector.textures;
      return pyramid ? pyramid.levels : 0;
    },
    draw(name, { layer = 0, level = 1, scale = 64 } = {}) {
      if (!passes[name]) throw new RangeError(`unknown view "${name}" (known: ${names.join(', ')})`);
      const textures = detector.textures;
      const inputs = inputsFor(name, textures);
      const { width, height } = textures.frame;
      const canvas = gl.canvas;
      if (canvas.width !== width) canvas.width = width;
      if (canvas.height !== height) canvas.height = height;
      const bins = detector.options.angleBins;
      const levels = textures.pyramid ? textures.pyramid.levels : 0;
      const values = {
        u_bins: bins,
        u_layer: ((Math.round(layer) % bins) + bins) % bins,
        u_level: Math.max(0, Math.min(levels, Math.round(level))), u_levels: levels,
        u_scale: Math.max(1, scale),
      };
      passes[name].run(null, inputs, { u_size: [width, height],
        ...Object.fromEntries(VIEWS[name].uses.map((u) => [u, values[u]])) });
      return { width, height };
    },
    dispose() {
      Object.values(passes).forEach((pass) => pass.dispose());
    },
  };
}
