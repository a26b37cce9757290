// Minimal demo: detect lines in an image and draw them over it, coloured by direction.
import { createLineDetector } from './lib/linemaps.js';

const status = document.getElementById('status');
const view = document.getElementById('view');
const fileInput = document.getElementById('file');

function show(message, isError = false) {
  status.textContent = message;
  status.className = isError ? 'error' : '';
}

function draw(image, result) {
  view.width = result.width;
  view.height = result.height;
  const ctx = view.getContext('2d');
  ctx.drawImage(image, 0, 0);
  ctx.fillStyle = 'rgba(0, 0, 0, 0.45)';
  ctx.fillRect(0, 0, view.width, view.height);
  ctx.lineWidth = 2;
  const { segments, stride, count } = result;
  for (let i = 0; i < count; i++) {
    const [x1, y1, x2, y2] = segments.subarray(i * stride, i * stride + 4);
    const hue = (Math.atan2(y2 - y1, x2 - x1) * 180 / Math.PI + 360) % 360;
    ctx.strokeStyle = `hsl(${hue} 90% 60%)`;
    ctx.beginPath();
    // Pixel centres are at integers in the detector, at +0.5 on a canvas.
    ctx.moveTo(x1 + 0.5, y1 + 0.5);
    ctx.lineTo(x2 + 0.5, y2 + 0.5);
    ctx.stroke();
  }
}

async function loadImage(url) {
  const image = new Image();
  image.src = url;
  await image.decode();
  return image;
}

async function main() {
  let detector;
  try {
    detector = await createLineDetector(document.getElementById('gl'));
  } catch (error) {
    show(`Cannot start the detector: ${error.message}`, true);
    return;
  }
  const info = detector.info();
  async function run(url, name) {
    try {
      const image = await loadImage(url);
      const result = detector.detect(image);
      draw(image, result);
      show(`${name}: ${result.count} segments in ${result.timings.total.toFixed(1)} ms ` +
        `(${info.unmaskedRenderer || info.renderer})`);
    } catch (error) {
      show(`${name}: ${error.message}`, true);
    }
  }
  fileInput.addEventListener('change', () => {
    const file = fileInput.files[0];
    if (file) run(URL.createObjectURL(file), file.name);
  });
  await run('assets/building.jpg', 'building.jpg');
}

main();
