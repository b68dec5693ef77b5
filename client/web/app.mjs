// marrt's page: reads its settings from the controls or the URL (?autostart=1&fov=DEG or
// &calibration=NAME, &size=WxH, &view=draw|composite, &scale=S, &access_token=T, &debug=1), opens a
// session over /v1/track and streams camera frames one at a time (the next is grabbed when the last
// is answered: the newest frame always wins, and the rate is the one the server keeps up with).
import { FrameGrabber, intrinsicsFromFov, openCamera } from './camera.mjs';
import { MapView } from './map_view.mjs';
import { ModelOverlay } from './model_overlay.mjs';
import { TrackSocket, loadProtocol } from './track_socket.mjs';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const kModels = [
  { modelId: 'cube', primitive: 'PRIMITIVE_CUBE' },
  { modelId: 'axes', primitive: 'PRIMITIVE_AXES' },
];

function log(line) {
  const pre = $('log');
  pre.textContent = `${line}\n${pre.textContent}`.slice(0, 4000);
  console.log(`marrt: ${line}`);
}

// What tests and scripts read (window.marrt): the session's responses and what the page did.
const debug = params.get('debug') === '1';
window.marrt = { ready: false, started: null, responses: [], sent: {}, shown: 0, anchors: [], ended: null };

function settingsFromPage() {
  const size = ($('size').value || '640x480').split('x').map(Number);
  return {
    width: size[0], height: size[1],
    fov: Number($('fov').value),
    calibration: $('calibration').value.trim(),
    view: $('view').value,
    scale: Number(params.get('scale') ?? 0.3),
    quality: Number(params.get('quality') ?? 0.85),
    token: params.get('access_token') ?? '',
  };
}

function applyUrlToControls() {
  if (params.has('size')) {
    const option = [...$('size').options].find((o) => o.value === params.get('size'));
    if (!option) $('size').add(new Option(params.get('size'), params.get('size')));
    $('size').value = params.get('size');
  }
  if (params.has('fov')) $('fov').value = params.get('fov');
  if (params.has('calibration')) $('calibration').value = params.get('calibration');
  if (params.has('view')) $('view').value = params.get('view');
}

class Session {
  constructor(protocol, settings) {
    this.protocol = protocol;
    this.settings = settings;
    this.sequence = 0;
    this.inFlight = null;  // {sequence, sentAt, canvas}
    this.posedTimes = [];
    this.latencies = [];
    this.running = false;
    this.video = document.createElement('video');
    this.frameCanvas = $('frame');
    this.overlay = null;
    this.map = new MapView($('map'), $('map-counts'));
    window.marrt.map = this.map;
  }

  openMessage() {
    const { width, height, fov, calibration, view, scale } = this.settings;
    const open = {
      cameraId: 'browser',
      outputs: {
        composite: { enabled: view === 'composite', everyNFrames: 1 },
        compositeJpegQuality: 80,
        map: { enabled: true, everyNFrames: 10 },
      },
      models: kModels.map(({ modelId, primitive }) => ({ modelId, primitive, anchorId: 'tap', scale })),
    };
    if (calibration) open.calibrationName = calibration;
    else open.camera = { ...intrinsicsFromFov(width, height, fov) };
    return open;
  }

  async start() {
    const { width, height, view, token, quality } = this.settings;
    this.frameCanvas.width = width;
    this.frameCanvas.height = height;
    $('models').width = width;
    $('models').height = height;
    $('stage').style.aspectRatio = `${width} / ${height}`;
    this.overlay = new ModelOverlay($('models'), kModels);
    this.overlay.setSize(width, height);
    $('models').style.display = view === 'draw' ? '' : 'none';
    await openCamera(this.video, { width, height });
    log(`camera ${this.video.videoWidth}x${this.video.videoHeight}, frames sent at ${width}x${height}`);
    this.grabber = new FrameGrabber(this.video, width, height, quality);
    this.socket = new TrackSocket(this.protocol, {
      token,
      handlers: { onResponse: (r) => this.onResponse(r), onEnd: (s) => this.onEnd(s) },
    });
    await this.socket.start(this.openMessage());
    this.running = true;
    this.startedAt = performance.now();
  }

  stop() {
    this.running = false;
    this.socket?.close();
    const stream = this.video.srcObject;
    if (stream) for (const track of stream.getTracks()) track.stop();
  }

  async sendNext() {
    if (!this.running || this.inFlight || !this.socket.isOpen) return;
    const sequence = ++this.sequence;
    this.inFlight = { sequence };
    const { canvas, jpeg } = await this.grabber.grab();
    if (!this.running || !this.socket.isOpen) { this.inFlight = null; return; }
    Object.assign(this.inFlight, { canvas, sentAt: performance.now() });
    if (debug) window.marrt.sent[sequence] = btoa(String.fromCharCode(...jpeg));
    this.socket.sendFrame(jpeg, sequence, (performance.now() - this.startedAt) / 1000);
  }

  onResponse(r) {
    if (r.started) {
      window.marrt.started = r.started;
      log(`session ${r.started.sessionId} on marrt-server ${r.started.serverVersion}`);
      $('reset').disabled = false;
      this.sendNext();
      return;
    }
    if (r.control) return this.onControl(r);
    if (r.error && !r.clientSequence) { log(`error in ${r.error.field}: ${r.error.message}`); return; }
    if (r.map) this.map.apply(r.map);
    if (!this.inFlight || r.clientSequence !== this.inFlight.sequence) return;
    const { canvas, sentAt } = this.inFlight;
    this.inFlight = null;
    const now = performance.now();
    this.latencies.push(now - sentAt);
    if (r.hasPose) this.posedTimes.push(now);
    this.record(r, now - sentAt);
    this.show(r, canvas);
    this.sendNext();
  }

  record(r, latencyMs) {
    const t = r.worldFromCam?.translation ?? {}, q = r.worldFromCam?.rotation ?? {};
    window.marrt.responses.push({
      sequence: r.clientSequence, state: r.state, hasPose: !!r.hasPose, latencyMs,
      models: (r.modelViews ?? []).length, revised: (r.revisedPoses ?? []).length,
      pose: r.hasPose ? [t.x ?? 0, t.y ?? 0, t.z ?? 0, q.x ?? 0, q.y ?? 0, q.z ?? 0, q.w ?? 1] : null,
      error: r.error ? `${r.error.field}: ${r.error.message}` : undefined,
    });
    if (r.error) log(`frame ${r.clientSequence}: ${r.error.field}: ${r.error.message}`);
    if (r.note) log(r.note);
  }

  show(r, sentCanvas) {
    window.marrt.shown = r.clientSequence;
    const context = this.frameCanvas.getContext('2d');
    if (r.composite?.data?.length) {
      const blob = new Blob([r.composite.data], { type: 'image/jpeg' });
      createImageBitmap(blob).then((bitmap) => context.drawImage(bitmap, 0, 0, this.frameCanvas.width, this.frameCanvas.height));
    } else {
      context.drawImage(sentCanvas, 0, 0);
    }
    if (this.settings.view === 'draw') this.overlay.draw(r.hasPose ? r.modelViews : []);
    this.showStatus(r);
  }

  showStatus(r) {
    const name = (r.state ?? 'TRACKING_STATE_UNSPECIFIED').replace('TRACKING_STATE_', '').toLowerCase();
    $('state').textContent = name.replace('_', ' ');
    $('state').className = name;
    const now = performance.now();
    this.posedTimes = this.posedTimes.filter((t) => now - t < 2000);
    $('fps').textContent = `${(this.posedTimes.length / 2).toFixed(1)} posed fps`;
    const recent = this.latencies.slice(-30).sort((a, b) => a - b);
    $('latency').textContent = `${recent[Math.floor(recent.length / 2)].toFixed(0)} ms`;
  }

  onControl(r) {
    const c = r.control;
    if (c.anchorPlaced) {
      const t = c.anchorPlaced.worldFromAnchor?.translation ?? {};
      window.marrt.anchors.push(c.anchorPlaced);
      log(`anchor ${c.anchorPlaced.anchorId} placed at (${[t.x, t.y, t.z].map((x) => (x ?? 0).toFixed(2)).join(', ')})`);
    } else if (c.reset) {
      log('map reset');
      this.map.clear();
    }
    if (r.error) log(`${r.error.field}: ${r.error.message}`);
  }

  onEnd(status) {
    this.running = false;
    window.marrt.ended = status;
    $('state').textContent = status.code === 'OK' ? 'ended' : `ended: ${status.code}`;
    $('state').className = status.code === 'OK' ? '' : 'lost';
    log(`session ended (${status.closeCode}) ${status.code}: ${status.message}`);
    $('start').textContent = 'Start';
    $('reset').disabled = true;
  }

  // A tap at client (x, y) on the stage: the image pixel under it.
  tap(x, y) {
    if (!this.running) return;
    const rect = this.frameCanvas.getBoundingClientRect();
    const u = ((x - rect.left) / rect.width) * this.settings.width - 0.5;
    const v = ((y - rect.top) / rect.height) * this.settings.height - 0.5;
    log(`tap at pixel (${u.toFixed(0)}, ${v.toFixed(0)})`);
    this.socket.placeAnchor('tap', u, v);
  }
}

async function main() {
  applyUrlToControls();
  let protocol;
  try {
    protocol = await loadProtocol();
  } catch (e) {
    log(`cannot load the protocol: ${e.message}`);
    return;
  }
  let session = null;
  const start = async () => {
    if (session?.running) { session.stop(); return; }
    session = new Session(protocol, settingsFromPage());
    window.marrt.session = session;
    $('start').textContent = 'Stop';
    try {
      await session.start();
    } catch (e) {
      log(`cannot start: ${e.message}`);
      $('state').textContent = 'error';
      $('start').textContent = 'Start';
      window.marrt.ended = { code: 'CLIENT', message: e.message };
    }
  };
  $('start').addEventListener('click', start);
  $('reset').addEventListener('click', () => session?.running && session.socket.reset());
  $('stage').addEventListener('pointerup', (e) => session?.tap(e.clientX, e.clientY));
  window.marrt.ready = true;
  if (params.get('autostart') === '1') start();
}

main();
