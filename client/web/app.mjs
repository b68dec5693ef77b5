// marrt's page: reads its settings from the controls or the URL (?autostart=1&fov=DEG or
// &calibration=NAME, &readout_ms=MS, &size=WxH, &view=draw|composite, &scale=S, &access_token=T,
// &session=ID&camera=NAME to create or join a named session (several cameras, one world frame),
// &debug=1), opens a session over /v1/track and streams camera frames one at a time (the next is
// grabbed when the last is answered: the newest frame always wins, and the rate is the one the
// server keeps up with).
import { FrameGrabber, intrinsicsFromFov, openCamera, readoutSeconds } from './camera.mjs';
import { MapView } from './map_view.mjs';
import { ModelOverlay } from './model_overlay.mjs';
import { TrackSocket, loadProtocol } from './track_socket.mjs';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const kModels = [
  { modelId: 'cube', primitive: 'PRIMITIVE_CUBE' },
  { modelId: 'axes', primitive: 'PRIMITIVE_AXES' },
];
const kAnswerTimeoutMs = 10000;  // the server answers every frame: silence this long is a dead link
const kMaxRejectedInRow = 5;     // the same error on every frame (a wrong size): stop, say why

// The token: taken from the URL once, then kept out of the address bar and the history.
const token = params.get('access_token') ?? '';
if (params.has('access_token')) {
  params.delete('access_token');
  history.replaceState(null, '', `${location.pathname}?${params}`);
}

let lastLine = '';
function log(line) {
  if (line === lastLine) return;  // a note repeated frame after frame is shown once
  lastLine = line;
  const pre = $('log');
  pre.textContent = `${line}\n${pre.textContent}`.slice(0, 4000);
  console.log(`marrt: ${line}`);
}

// What tests and scripts read (window.marrt): the session's recent responses and what the page
// did; with debug=1 also every sent JPEG (base64), for comparing poses with ground truth.
const debug = params.get('debug') === '1';
const kKeep = debug ? 20000 : 300;
function pushCapped(array, item) {
  array.push(item);
  if (array.length > kKeep) array.splice(0, array.length - kKeep);
}
function base64(bytes) {
  let s = '';
  for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
  return btoa(s);
}
window.marrt = { ready: false, session: null };
function resetRecord() {
  Object.assign(window.marrt, { started: null, responses: [], sent: {}, shown: 0, anchors: [], anchorMisses: [], ended: null });
}
resetRecord();

function settingsFromPage() {
  const size = ($('size').value || '640x480').split('x').map(Number);
  return {
    width: size[0], height: size[1],
    fov: Number($('fov').value),
    readoutMs: $('readout').value.trim(),
    calibration: $('calibration').value.trim(),
    view: $('view').value,
    scale: Number(params.get('scale') ?? 0.3),
    quality: Number(params.get('quality') ?? 0.85),
    token,
    // A named session to create or join: the server's own id when empty. Every camera of one
    // session gives its own camera name.
    session: params.get('session') ?? '',
    camera: params.get('camera') || 'browser',
  };
}

function applyUrlToControls() {
  if (params.has('size')) {
    const option = [...$('size').options].find((o) => o.value === params.get('size'));
    if (!option) $('size').add(new Option(params.get('size'), params.get('size')));
    $('size').value = params.get('size');
  }
  if (params.has('fov')) $('fov').value = params.get('fov');
  if (params.has('readout_ms')) $('readout').value = params.get('readout_ms');
  if (params.has('calibration')) $('calibration').value = params.get('calibration');
  if (params.has('view')) $('view').value = params.get('view');
}

// A quaternion and translation from a Transform object (fields at 0 are left out on the wire).
function poseArray(transform) {
  const t = transform?.translation ?? {}, q = transform?.rotation;
  const r = q ? [q.x ?? 0, q.y ?? 0, q.z ?? 0, q.w ?? 0] : [0, 0, 0, 1];
  return [t.x ?? 0, t.y ?? 0, t.z ?? 0, ...r];
}

class Session {
  // overlay, map: the page's one ModelOverlay and MapView (their WebGL contexts outlive sessions).
  constructor(protocol, settings, overlay, map) {
    this.protocol = protocol;
    this.settings = settings;
    this.overlay = overlay;
    this.map = map;
    this.sequence = 0;
    this.inFlight = null;  // {sequence, sentAt, canvas, timer}
    this.posedTimes = [];
    this.latencies = [];
    this.rejectedInRow = 0;
    this.running = false;
    this.cancelled = false;
    this.ended = false;
    this.video = document.createElement('video');
    this.frameCanvas = $('frame');
  }

  get current() { return window.marrt.session === this; }

  openMessage() {
    const { width, height, fov, readoutMs, calibration, view, scale, session, camera } = this.settings;
    const open = {
      sessionId: session,
      cameraId: camera,
      outputs: {
        composite: { enabled: view === 'composite', everyNFrames: 1 },
        compositeJpegQuality: 80,
        map: { enabled: true, everyNFrames: 10 },
      },
      models: kModels.map(({ modelId, primitive }) => ({ modelId, primitive, anchorId: 'tap', scale })),
    };
    if (calibration) {
      open.calibrationName = calibration;
      if (readoutMs) log('the stored calibration gives the rolling-shutter readout: the one typed here is not sent');
    } else {
      open.camera = { ...intrinsicsFromFov(width, height, fov), ...readoutSeconds(readoutMs) };
    }
    return open;
  }

  async start() {
    const { width, height, view, quality } = this.settings;
    this.frameCanvas.width = width;
    this.frameCanvas.height = height;
    $('stage').style.setProperty('--ar', `${width} / ${height}`);
    this.overlay.setSize(width, height);
    this.overlay.draw([]);
    this.map.clear();
    $('models').style.display = view === 'draw' ? '' : 'none';
    await openCamera(this.video, { width, height });
    if (this.cancelled) { this.releaseCamera(); return; }
    const [vw, vh] = [this.video.videoWidth, this.video.videoHeight];
    log(`camera ${vw}x${vh}, frames sent at ${width}x${height}`);
    if ((vh > vw) !== (height > width)) log('the camera gives portrait frames: hold the phone sideways, or pick a portrait size');
    this.video.addEventListener('resize', () => {
      if (this.running && (this.video.videoWidth !== vw || this.video.videoHeight !== vh)) {
        log('the camera changed its size (the phone turned?): the session stops, start it again');
        this.stop();
      }
    });
    this.grabber = new FrameGrabber(this.video, width, height, quality);
    this.socket = new TrackSocket(this.protocol, {
      token: this.settings.token,
      session: this.settings.session,
      handlers: { onResponse: (r) => this.onResponse(r), onEnd: (s) => this.onEnd(s) },
    });
    await this.socket.start(this.openMessage());
    if (this.cancelled) { this.socket.close(); return; }
    this.running = true;
    this.startedAt = performance.now();
  }

  releaseCamera() {
    const stream = this.video.srcObject;
    if (stream) for (const track of stream.getTracks()) track.stop();
    this.video.srcObject = null;
  }

  stop() {
    this.cancelled = true;
    this.running = false;
    this.socket?.close();
    this.releaseCamera();
  }

  async sendNext() {
    if (!this.running || this.inFlight || !this.socket.isOpen) return;
    const sequence = ++this.sequence;
    this.inFlight = { sequence };
    try {
      const { canvas, jpeg } = await this.grabber.grab();
      if (!this.running || !this.socket.isOpen) { this.inFlight = null; return; }
      Object.assign(this.inFlight, { canvas, sentAt: performance.now() });
      if (debug) {
        window.marrt.sent[sequence] = base64(jpeg);
        delete window.marrt.sent[sequence - kKeep];
      }
      this.socket.sendFrame(jpeg, sequence, (performance.now() - this.startedAt) / 1000);
      this.inFlight.timer = setTimeout(() => {
        log(`frame ${sequence}: no answer in ${kAnswerTimeoutMs / 1000} s; the connection is gone`);
        this.socket.abort();
      }, kAnswerTimeoutMs);
    } catch (e) {
      log(`frame ${sequence}: ${e.message}`);
      this.inFlight = null;
      setTimeout(() => this.sendNext(), 200);
    }
  }

  onResponse(r) {
    if (!this.current) return;
    if (r.map) this.map.apply(r.map);  // on whichever response carries it
    if (r.started) {
      window.marrt.started = r.started;
      log(`session ${r.started.sessionId} on marrt-server ${r.started.serverId || ''} ${r.started.serverVersion}`);
      $('reset').disabled = false;
      this.sendNext();
      return;
    }
    if (r.draining) {  // the stream ends after the grace; Start again reaches a live server
      log(`the server drains (${r.draining.reason}): this session ends in ${r.draining.graceS ?? 0} s`);
      return;
    }
    if (r.control) { this.onControl(r); return; }
    if (r.error && !r.clientSequence) { this.onControl(r); return; }  // a control refused
    if (!this.inFlight || r.clientSequence !== this.inFlight.sequence) return;
    const { canvas, sentAt, timer } = this.inFlight;
    clearTimeout(timer);
    this.inFlight = null;
    let delayMs = 0;
    try {
      const now = performance.now();
      this.latencies.push(now - sentAt);
      if (this.latencies.length > 30) this.latencies.shift();
      if (r.hasPose) this.posedTimes.push(now);
      this.record(r, now - sentAt);
      const rejected = r.state === 'TRACKING_STATE_REJECTED';
      this.rejectedInRow = rejected ? this.rejectedInRow + 1 : 0;
      if (this.rejectedInRow >= kMaxRejectedInRow) {
        log(`stopping: ${kMaxRejectedInRow} frames in a row refused (${r.error?.field}: ${r.error?.message})`);
        this.stop();
        return;
      }
      // A dropped or refused frame keeps the last registered view on screen.
      if (rejected || r.state === 'TRACKING_STATE_DROPPED') this.showStatus(r);
      else this.show(r, canvas);
      if (r.dropReason === 'DROP_REASON_RATE_LIMITED') delayMs = 100;
    } catch (e) {
      log(`cannot show frame ${r.clientSequence}: ${e.message}`);
    } finally {
      if (delayMs > 0) setTimeout(() => this.sendNext(), delayMs);
      else this.sendNext();
    }
  }

  record(r, latencyMs) {
    pushCapped(window.marrt.responses, {
      sequence: r.clientSequence, state: r.state, hasPose: !!r.hasPose, latencyMs,
      models: (r.modelViews ?? []).length, revised: (r.revisedPoses ?? []).length,
      pose: r.hasPose ? poseArray(r.worldFromCam) : null,
      error: r.error ? `${r.error.field}: ${r.error.message}` : undefined,
    });
    if (r.error) log(`frame ${r.clientSequence}: ${r.error.field}: ${r.error.message}`);
    if (r.note) log(r.note);
  }

  show(r, sentCanvas) {
    const context = this.frameCanvas.getContext('2d');
    const sequence = r.clientSequence;
    if (r.composite?.data?.length) {
      const blob = new Blob([r.composite.data], { type: 'image/jpeg' });
      createImageBitmap(blob).then((bitmap) => {
        if (sequence >= window.marrt.shown && this.current) {
          context.drawImage(bitmap, 0, 0, this.frameCanvas.width, this.frameCanvas.height);
          window.marrt.shown = sequence;
        }
        bitmap.close();
      }).catch((e) => log(`composite of frame ${sequence}: ${e.message}`));
    } else {
      context.drawImage(sentCanvas, 0, 0);
      window.marrt.shown = sequence;
    }
    if (this.settings.view === 'draw') this.overlay.draw(r.hasPose ? r.modelViews : []);
    this.showStatus(r);
  }

  showStatus(r) {
    const state = typeof r.state === 'string' ? r.state : `TRACKING_STATE_${r.state ?? 'UNSPECIFIED'}`;
    const name = state.replace('TRACKING_STATE_', '').toLowerCase();
    $('state').textContent = name.replace('_', ' ');
    $('state').className = name;
    const now = performance.now();
    this.posedTimes = this.posedTimes.filter((t) => now - t < 2000);
    $('fps').textContent = `${(this.posedTimes.length / 2).toFixed(1)} posed fps`;
    const recent = [...this.latencies].sort((a, b) => a - b);
    if (recent.length) $('latency').textContent = `${recent[Math.floor(recent.length / 2)].toFixed(0)} ms`;
  }

  // A control's answer: its result, or (no result) the error that refused it.
  onControl(r) {
    const c = r.control ?? {};
    if (c.anchorPlaced) {
      const t = c.anchorPlaced.worldFromAnchor?.translation ?? {};
      window.marrt.anchors.push(c.anchorPlaced);
      log(`anchor ${c.anchorPlaced.anchorId} placed at (${[t.x, t.y, t.z].map((x) => (x ?? 0).toFixed(2)).join(', ')})`);
    } else if (c.reset) {
      log('map reset');
    }
    if (r.error) {
      if (r.error.field?.startsWith('control.place_anchor')) window.marrt.anchorMisses.push(r.error.message);
      log(`${r.error.field}: ${r.error.message}${r.error.field?.startsWith('control.place_anchor') ? ' (tap again)' : ''}`);
    }
  }

  onEnd(status) {
    this.running = false;
    this.ended = true;
    if (this.inFlight?.timer) clearTimeout(this.inFlight.timer);
    this.inFlight = null;
    this.releaseCamera();
    if (!this.current) return;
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
  let protocol, overlay, map;
  try {
    protocol = await loadProtocol();
    overlay = new ModelOverlay($('models'), kModels);
    map = new MapView($('map'), $('map-counts'));
    window.marrt.map = map;
  } catch (e) {
    log(`cannot start the page: ${e.message}`);
    window.marrt.ended = { code: 'CLIENT', message: e.message };
    return;
  }
  let busy = false;
  const start = async () => {
    if (busy) return;
    const running = window.marrt.session;
    if (running && !running.ended && !running.cancelled) {
      running.stop();
      $('start').textContent = 'Start';
      return;
    }
    busy = true;
    $('start').disabled = true;
    resetRecord();
    const session = new Session(protocol, settingsFromPage(), overlay, map);
    window.marrt.session = session;
    $('start').textContent = 'Stop';
    try {
      await session.start();
    } catch (e) {
      session.stop();
      log(`cannot start: ${e.message}`);
      $('state').textContent = 'error';
      $('start').textContent = 'Start';
      window.marrt.ended = { code: 'CLIENT', message: e.message };
    } finally {
      busy = false;
      $('start').disabled = false;
    }
  };
  $('start').addEventListener('click', start);
  $('reset').addEventListener('click', () => window.marrt.session?.running && window.marrt.session.socket.reset());
  // A tap, not the end of a drag or a second finger.
  let down = null;
  $('stage').addEventListener('pointerdown', (e) => { down = e.isPrimary && e.button === 0 ? [e.clientX, e.clientY] : null; });
  $('stage').addEventListener('pointerup', (e) => {
    if (down && Math.hypot(e.clientX - down[0], e.clientY - down[1]) < 12) window.marrt.session?.tap(e.clientX, e.clientY);
    down = null;
  });
  window.marrt.ready = true;
  if (params.get('autostart') === '1') start();
}

main();
