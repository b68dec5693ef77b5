// The page's camera: getUserMedia (the rear camera on a phone), frames drawn at the session's size
// (centre-cropped to its aspect ratio) and encoded as JPEG, and intrinsics from a field of view.

export async function openCamera(video, { width, height, facingMode = 'environment' }) {
  if (!navigator.mediaDevices?.getUserMedia) {
    throw new Error('this browser has no camera API here (a page needs https:// or localhost for the camera)');
  }
  const stream = await navigator.mediaDevices.getUserMedia({
    audio: false,
    video: { facingMode: { ideal: facingMode }, width: { ideal: width }, height: { ideal: height },
             aspectRatio: { ideal: width / height } },
  });
  video.srcObject = stream;
  video.muted = true;
  video.playsInline = true;
  await video.play();
  if (!video.videoWidth) await new Promise((resolve) => video.addEventListener('loadedmetadata', resolve, { once: true }));
  return stream;
}

// Pinhole intrinsics of a width x height image whose horizontal field of view is fovDeg, with the
// principal point at the centre: what a camera without a stored calibration is assumed to be.
export function intrinsicsFromFov(width, height, fovDeg) {
  if (!(fovDeg > 1 && fovDeg < 179)) throw new Error(`fov ${fovDeg}° is outside (1°, 179°)`);
  const f = (width / 2) / Math.tan((fovDeg * Math.PI / 180) / 2);
  return { width, height, fx: f, fy: f, cx: (width - 1) / 2, cy: (height - 1) / 2 };
}

// The rolling shutter's readout (top row to bottom row) typed in milliseconds, as the open's
// camera field: {} for none (blank or 0, a global shutter), else {readoutS}. The server bounds it
// (open.camera.readout_s, at most 0.25 s); here only what is not a number is refused.
export function readoutSeconds(text) {
  if (text === '' || text === undefined) return {};
  const ms = Number(text);
  if (!Number.isFinite(ms) || ms < 0) throw new Error(`rolling-shutter readout "${text}" is not a number of milliseconds >= 0`);
  return ms > 0 ? { readoutS: ms / 1000 } : {};
}

// Grabs the video's current frame at width x height into a canvas (the frame a pose belongs to is
// shown from it, before the next grab) and encodes it as JPEG. One canvas for the session: phones
// cap the memory of canvases.
export class FrameGrabber {
  constructor(video, width, height, quality = 0.85) {
    this.video = video;
    this.width = width;
    this.height = height;
    this.quality = quality;
    this.canvas = document.createElement('canvas');
    this.canvas.width = width;
    this.canvas.height = height;
    this.context = this.canvas.getContext('2d');
    if (!this.context) throw new Error('this browser gives no 2-D canvas');
  }

  // {canvas, jpeg: Uint8Array}
  async grab() {
    const { videoWidth: vw, videoHeight: vh } = this.video;
    if (!vw || !vh) throw new Error('the camera gives no picture');
    const scale = Math.max(this.width / vw, this.height / vh);  // cover: crop, never stretch
    const sw = this.width / scale, sh = this.height / scale;
    this.context.drawImage(this.video, (vw - sw) / 2, (vh - sh) / 2, sw, sh, 0, 0, this.width, this.height);
    const blob = await new Promise((resolve) => this.canvas.toBlob(resolve, 'image/jpeg', this.quality));
    if (!blob) throw new Error('the browser could not encode the frame as JPEG');
    return { canvas: this.canvas, jpeg: new Uint8Array(await blob.arrayBuffer()) };
  }
}
