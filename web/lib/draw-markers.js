// Draws a frame's markers (detect()'s `frame.markers`) on a 2-D canvas: each outline (its
// first side, from the marker's own top-left, thicker), its id, and — when the frame has a
// pose — the marker's axes projected through the camera (x red, y green, z blue, each half a
// side long; z out of the marker's face). For the demo and the embedding example.

/** The pixel of camera-frame point p (pinhole {fx, fy, cx, cy}; pixel centres at integers). */
function project(cam, p) {
  return [cam.fx * p[0] / p[2] + cam.cx, cam.fy * p[1] / p[2] + cam.cy];
}

/**
 * Draws `markers` onto `ctx` (canvas pixels = frame pixels). `camera` and `size` are the
 * marker options the pose was solved with (needed only for the axes).
 */
export function drawMarkers(ctx, markers, { camera = null, size = 1 } = {}) {
  if (!markers) return;
  const width = Math.max(2, ctx.canvas.width / 320);
  ctx.save();
  ctx.lineJoin = 'round';
  ctx.lineCap = 'round';
  // A canvas puts pixel centres at +0.5; the detector at integers.
  ctx.translate(0.5, 0.5);
  for (let k = 0; k < markers.count; k++) {
    const c = markers.corners.subarray(k * 8, k * 8 + 8);
    for (const pass of ['under', 'colour']) {
      ctx.strokeStyle = pass === 'under' ? 'rgb(0 0 0 / 70%)' : 'rgb(255 40 200)';
      ctx.lineWidth = pass === 'under' ? width + 3 : width;
      ctx.beginPath();
      ctx.moveTo(c[0], c[1]);
      for (let i = 1; i <= 4; i++) ctx.lineTo(c[(i % 4) * 2], c[(i % 4) * 2 + 1]);
      ctx.stroke();
      ctx.lineWidth = pass === 'under' ? width * 2 + 3 : width * 2; // the top side
      ctx.beginPath();
      ctx.moveTo(c[0], c[1]);
      ctx.lineTo(c[2], c[3]);
      ctx.stroke();
    }
    if (markers.rotation && camera && Number.isFinite(markers.rotation[k * 9])) {
      const R = markers.rotation.subarray(k * 9, k * 9 + 9);
      const t = markers.translation.subarray(k * 3, k * 3 + 3);
      const origin = project(camera, t);
      const half = size / 2;
      const axes = [['rgb(255 60 60)', 0], ['rgb(60 230 60)', 1], ['rgb(70 140 255)', 2]];
      for (const [colour, a] of axes) {
        // column a of R is the marker's axis a in camera coordinates
        const tip = project(camera, [t[0] + R[a] * half, t[1] + R[3 + a] * half,
          t[2] + R[6 + a] * half]);
        ctx.strokeStyle = colour;
        ctx.lineWidth = width * 1.5;
        ctx.beginPath();
        ctx.moveTo(origin[0], origin[1]);
        ctx.lineTo(tip[0], tip[1]);
        ctx.stroke();
      }
    }
    const cx = (c[0] + c[2] + c[4] + c[6]) / 4;
    const cy = (c[1] + c[3] + c[5] + c[7]) / 4;
    const label = String(markers.ids[k]);
    ctx.font = `bold ${Math.round(width * 7)}px sans-serif`;
    ctx.textAlign = 'center';
    ctx.textBaseline = 'middle';
    ctx.lineWidth = width * 2;
    ctx.strokeStyle = 'rgb(0 0 0 / 80%)';
    ctx.strokeText(label, cx, cy);
    ctx.fillStyle = 'rgb(255 255 255)';
    ctx.fillText(label, cx, cy);
  }
  ctx.restore();
}
