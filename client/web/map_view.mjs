// The session's map in 3-D beside the video (outputs.map, like stella_vslam's viewer): the map
// points in their colours and the keyframes as small camera frusta, kept as a copy that each
// MapUpdate (a delta: removals, then additions and moves) brings up to date. Drag to orbit, pinch
// or scroll to zoom (three's OrbitControls); the view follows the map until the user moves it.
import * as THREE from 'three';
import { OrbitControls } from './vendor/three/OrbitControls.js';

const kMaxPoints = 200000;  // the copy's capacity; a bigger map shows its first points only

export class MapView {
  constructor(canvas, countsElement) {
    this.countsElement = countsElement;
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true });
    this.renderer.setClearColor(0x101010, 1);
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(60, canvas.width / canvas.height, 0.01, 1e4);
    this.camera.up.set(0, -1, 0);  // the map's world frame is the first camera's: y down
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.addEventListener('start', () => { this.userMoved = true; });
    this.controls.addEventListener('change', () => { this.needsRender = true; });
    this.userMoved = false;
    this.points = new Map();     // id -> {position: [x, y, z], rgb, observations}
    this.keyframes = new Map();  // id -> THREE.Object3D
    this.geometry = new THREE.BufferGeometry();
    this.positions = new Float32Array(kMaxPoints * 3);
    this.colours = new Float32Array(kMaxPoints * 3);
    this.geometry.setAttribute('position', new THREE.BufferAttribute(this.positions, 3));
    this.geometry.setAttribute('color', new THREE.BufferAttribute(this.colours, 3));
    this.cloud = new THREE.Points(this.geometry, new THREE.PointsMaterial({ size: 3, sizeAttenuation: false, vertexColors: true }));
    this.scene.add(this.cloud);
    this.frustum = new THREE.BufferGeometry().setFromPoints(
      [[0, 0, 0], [1, 0.75, 1.5], [0, 0, 0], [-1, 0.75, 1.5], [0, 0, 0], [1, -0.75, 1.5], [0, 0, 0], [-1, -0.75, 1.5],
        [1, 0.75, 1.5], [-1, 0.75, 1.5], [-1, 0.75, 1.5], [-1, -0.75, 1.5], [-1, -0.75, 1.5], [1, -0.75, 1.5],
        [1, -0.75, 1.5], [1, 0.75, 1.5]].map(([x, y, z]) => new THREE.Vector3(x, y, z)));
    this.frustumMaterial = new THREE.LineBasicMaterial({ color: 0x40a0ff });
    this.frustumSize = 0.1;
    this.dirty = true;
    this.needsRender = true;
    const loop = () => { this.render(); requestAnimationFrame(loop); };
    requestAnimationFrame(loop);
  }

  // update: a TrackResponse's map (MapUpdate) as a plain object.
  apply(update) {
    this.totals = { points: update.totalPoints ?? 0, keyframes: update.totalKeyframes ?? 0 };
    for (const id of update.removedPointIds ?? []) this.points.delete(id);
    for (const id of update.removedKeyframeIds ?? []) {
      this.scene.remove(this.keyframes.get(id));
      this.keyframes.delete(id);
    }
    for (const p of update.points ?? []) {
      const { x = 0, y = 0, z = 0 } = p.position ?? {};
      this.points.set(p.pointId, { position: [x, y, z], rgb: p.rgb ?? 0x808080, observations: p.observations ?? 0 });
    }
    for (const k of update.keyframes ?? []) {
      let object = this.keyframes.get(k.keyframeId);
      if (!object) {
        object = new THREE.LineSegments(this.frustum, this.frustumMaterial);
        object.matrixAutoUpdate = false;
        this.keyframes.set(k.keyframeId, object);
        this.scene.add(object);
      }
      const { rotation: q, translation: t = {} } = k.worldFromCam ?? {};
      object.userData.position = new THREE.Vector3(t.x ?? 0, t.y ?? 0, t.z ?? 0);
      object.userData.rotation = q ? new THREE.Quaternion(q.x ?? 0, q.y ?? 0, q.z ?? 0, q.w ?? 0) : new THREE.Quaternion();
    }
    this.dirty = true;
  }

  clear() {
    this.apply({ removedPointIds: [...this.points.keys()], removedKeyframeIds: [...this.keyframes.keys()] });
  }

  // What a test or a user can read: the copy's size.
  get counts() { return { points: this.points.size, keyframes: this.keyframes.size }; }

  // The copy as arrays: points [id, x, y, z, rgb, observations], keyframes [id, tx, ty, tz, qx, qy, qz, qw].
  export() {
    return {
      totals: this.totals,
      points: [...this.points].map(([id, p]) => [id, ...p.position, p.rgb, p.observations]),
      keyframes: [...this.keyframes].map(([id, o]) => [id, ...o.userData.position.toArray(), ...o.userData.rotation.toArray()]),
    };
  }

  rebuild() {
    let n = 0;
    const box = new THREE.Box3(), v = new THREE.Vector3();
    for (const { position, rgb } of this.points.values()) {
      if (n >= kMaxPoints) break;
      this.positions.set(position, 3 * n);
      this.colours[3 * n] = ((rgb >> 16) & 255) / 255;
      this.colours[3 * n + 1] = ((rgb >> 8) & 255) / 255;
      this.colours[3 * n + 2] = (rgb & 255) / 255;
      box.expandByPoint(v.fromArray(position));
      ++n;
    }
    this.geometry.setDrawRange(0, n);
    for (const attribute of [this.geometry.attributes.position, this.geometry.attributes.color]) {
      attribute.clearUpdateRanges();  // upload what is drawn, not the whole capacity
      attribute.addUpdateRange(0, 3 * n);
      attribute.needsUpdate = true;
    }
    this.geometry.computeBoundingSphere();
    for (const object of this.keyframes.values()) box.expandByPoint(object.userData.position);
    const size = Math.max(box.isEmpty() ? 1 : box.getSize(new THREE.Vector3()).length(), 1e-3);
    this.frustumSize = 0.03 * size;
    for (const object of this.keyframes.values()) {
      object.matrix.compose(object.userData.position, object.userData.rotation,
        new THREE.Vector3(this.frustumSize, this.frustumSize, this.frustumSize));
      object.matrixWorldNeedsUpdate = true;
    }
    if (!this.userMoved && !box.isEmpty()) {  // look at the map from behind its first camera, above
      const centre = box.getCenter(new THREE.Vector3());
      this.controls.target.copy(centre);
      this.camera.position.copy(centre).add(new THREE.Vector3(0, -0.6 * size, -0.9 * size));
      this.camera.far = 20 * size;
      this.camera.near = 0.001 * size;
      this.camera.updateProjectionMatrix();
    }
    if (this.countsElement) this.countsElement.textContent = `${this.points.size} points, ${this.keyframes.size} keyframes`;
  }

  // Draws when something changed (an update, the user's orbit), not on every animation frame.
  render() {
    if (this.dirty) { this.rebuild(); this.dirty = false; this.needsRender = true; }
    this.controls.update();
    if (!this.needsRender) return;
    this.needsRender = false;
    this.renderer.render(this.scene, this.camera);
  }
}
