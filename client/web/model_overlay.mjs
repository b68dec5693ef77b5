// Draws the session's virtual models over a frame from the server's ModelView matrices (standard
// OpenGL: model_view = gl_camera_from_model with the model's scale, projection = clip_from_gl_camera
// for the frame's intrinsics, both column-major), so a model covers the pixels the server's own
// compositor (Register, thesis 4.5) would give it. The page knows each model's geometry because it
// chose the primitives: the same shapes as server/core/register/mesh.cc (unit size).
import * as THREE from 'three';

// Face colours of the built-in cube in BoxGeometry's face order (+x, -x, +y, -y, +z, -z), as the server's.
const kCubeFaces = [0xff0000, 0x00ffff, 0x00ff00, 0xff00ff, 0x0000ff, 0xffff00];

function litMaterial(color) { return new THREE.MeshLambertMaterial({ color }); }

// Side 1, base on z = 0 (the anchor's surface), centred on the anchor.
function makeCube() {
  const geometry = new THREE.BoxGeometry(1, 1, 1).translate(0, 0, 0.5);
  return new THREE.Mesh(geometry, kCubeFaces.map(litMaterial));
}

// Three bars of length 1 from the origin: x red, y green, z blue.
function makeAxes() {
  const group = new THREE.Group();
  const h = 1 / 25;  // cross-section, as MakeAxes's length / 50 half-width
  [[0xff0000, [1, h, h]], [0x00ff00, [h, 1, h]], [0x0000ff, [h, h, 1]]].forEach(([color, size], axis) => {
    const geometry = new THREE.BoxGeometry(...size);
    geometry.translate(axis === 0 ? 0.5 : 0, axis === 1 ? 0.5 : 0, axis === 2 ? 0.5 : 0);
    group.add(new THREE.Mesh(geometry, litMaterial(color)));
  });
  return group;
}

// A 1 x 1 grid of 10 cells in the anchor's plane.
function makeGrid() {
  const grid = new THREE.GridHelper(1, 10, 0xb3b3b3, 0xb3b3b3);
  grid.rotation.x = Math.PI / 2;  // GridHelper lies in x-z; the anchor's surface is x-y
  grid.updateMatrix();
  const group = new THREE.Group();
  group.add(grid);
  return group;
}

export const kPrimitives = { PRIMITIVE_CUBE: makeCube, PRIMITIVE_AXES: makeAxes, PRIMITIVE_GRID: makeGrid };

export class ModelOverlay {
  // canvas: a transparent canvas over the frame, its size the frame's.
  constructor(canvas, models) {
    this.renderer = new THREE.WebGLRenderer({ canvas, alpha: true, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setClearColor(0x000000, 0);
    this.scene = new THREE.Scene();
    this.scene.add(new THREE.AmbientLight(0xffffff, 0.6));
    const light = new THREE.DirectionalLight(0xffffff, 1.6);
    light.position.set(0.3, 0.5, 1);  // in the camera's frame: the camera stays at the origin
    this.scene.add(light);
    this.camera = new THREE.Camera();  // identity pose; its projection comes from the server
    this.objects = new Map();
    for (const { modelId, primitive } of models) {
      const object = new THREE.Group();
      object.add(kPrimitives[primitive]());
      object.matrixAutoUpdate = false;
      object.visible = false;
      this.objects.set(modelId, object);
      this.scene.add(object);
    }
  }

  setSize(width, height) { this.renderer.setSize(width, height, false); }

  // modelViews: the response's model_views (those of models whose anchor is in the map).
  draw(modelViews = []) {
    for (const object of this.objects.values()) object.visible = false;
    for (const { modelId, modelView, projection } of modelViews) {
      const object = this.objects.get(modelId);
      if (!object || modelView?.length !== 16 || projection?.length !== 16) continue;
      object.matrix.fromArray(modelView);
      object.matrixWorldNeedsUpdate = true;
      object.visible = true;
      this.camera.projectionMatrix.fromArray(projection);
      this.camera.projectionMatrixInverse.copy(this.camera.projectionMatrix).invert();
    }
    this.renderer.render(this.scene, this.camera);
  }

  clear() { this.renderer.clear(); }
}
