// The frames' shapes in the viewer. The snapshot gives a frame's geometry: each shape's kind
// (box, cylinder, sphere, mesh), size, role, origin in the frame (translation, rotation
// [w, x, y, z]) and colour (rgba, or null). Boxes, cylinders and spheres become one three.js
// instance each: visual ones shaded in their colours (grey without one), collision ones
// orange wire frames; mesh files are drawn by meshes.js. A cylinder is about z (URDF's), which
// three.js makes about y: it is turned a quarter about x. Each instance's matrix is its
// frame's pose in the fixed frame times its origin, set by placeShapes (from geometry.js)
// whenever the poses change.

import * as THREE from "three";

export const COLLISION = new THREE.MeshBasicMaterial({ color: 0xff7f00, wireframe: true });
export const NO_COLOR = [0.62, 0.62, 0.62, 1];
const CYLINDER_TO_Z = new THREE.Matrix4().makeRotationX(Math.PI / 2);

/** The light the shaded shapes need (lines and points ignore it). */
export function addLights(scene) {
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8a8a, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.4);
  sun.position.set(0.4, -0.6, 1);
  scene.add(sun);
}

/** The triangles of a box, cylinder or sphere; round ones coarser when there are many
 * (`many`), which a software renderer (headless Chromium's) needs to stay interactive. */
function shapeGeometry(s, many) {
  const around = many ? 8 : 24;
  if (s.shape === "box") return new THREE.BoxGeometry(...s.size);
  if (s.shape === "sphere") return new THREE.SphereGeometry(s.size[0], around, around * 3 / 4);
  return new THREE.CylinderGeometry(s.size[0], s.size[0], s.size[1], around).applyMatrix4(CYLINDER_TO_Z);
}

const MANY = 200;  // round shapes past which they are drawn coarser

/** Fill `group` with the drawable shapes of `shapes` (frame name -> list of shapes): one
 * instanced mesh per kind, size, role and colour (a draw call for each such set, not for each
 * shape: a thousand shapes stay quick), each instance a shape of one frame. */
export function buildShapes(group, shapes) {
  for (const mesh of group.children) {
    mesh.geometry.dispose();
    if (mesh.material !== COLLISION) mesh.material.dispose();
    mesh.dispose();
  }
  group.clear();
  const sets = new Map();
  for (const [frame, list] of shapes) {
    for (const s of list) {
      if (s.shape === "mesh") continue;  // (meshes.js draws it)
      const rgba = s.role === "visual" ? (s.rgba || NO_COLOR) : null;
      const key = JSON.stringify([s.shape, s.size, s.role, rgba]);
      if (!sets.has(key)) sets.set(key, { shape: s.shape, size: s.size, role: s.role, rgba, items: [] });
      const [w, x, y, z] = s.rotation;
      sets.get(key).items.push({ frame, local: new THREE.Matrix4().compose(
        new THREE.Vector3(...s.translation), new THREE.Quaternion(x, y, z, w), new THREE.Vector3(1, 1, 1)) });
    }
  }
  const many = [...sets.values()].reduce((n, set) => n + set.items.length, 0) > MANY;
  for (const set of sets.values()) {
    let material = COLLISION;
    if (set.rgba !== null) {
      const [r, g, b, a] = set.rgba;
      material = new THREE.MeshLambertMaterial({ color: new THREE.Color(r, g, b), transparent: a < 1, opacity: a });
    }
    const mesh = new THREE.InstancedMesh(shapeGeometry(set, many), material, set.items.length);
    mesh.userData = { role: set.role, shape: set.shape, items: set.items, shown: set.items.map(() => false) };
    group.add(mesh);
  }
}

const HIDDEN = new THREE.Matrix4().makeScale(0, 0, 0);

/** Pose every shape of `group` in its frame (`poseOf(frame)`: a Matrix4), shown when its frame
 * is drawn (`has(frame)`) and its role is on in `show`. */
export function placeShapes(group, has, poseOf, show) {
  const m = new THREE.Matrix4();
  for (const mesh of group.children) {
    const { role, items, shown } = mesh.userData;
    mesh.visible = show[role];
    if (!mesh.visible) continue;
    items.forEach(({ frame, local }, k) => {
      shown[k] = has(frame);
      mesh.setMatrixAt(k, shown[k] ? m.multiplyMatrices(poseOf(frame), local) : HIDDEN);
    });
    mesh.instanceMatrix.needsUpdate = true;
    mesh.computeBoundingSphere();
    mesh.computeBoundingBox();
  }
}

/** Every shape drawn, for tests: {frame, role, shape, visible, color [r, g, b] | null (a wire
 * frame), matrix (16 numbers, column-major: its pose in the fixed frame; null when hidden)}. */
export function shapeInfo(mesh) {
  const { role, shape, items, shown } = mesh.userData;
  const color = mesh.material === COLLISION ? null : mesh.material.color.toArray();
  const m = new THREE.Matrix4();
  return items.map(({ frame }, k) => {
    const visible = mesh.visible && shown[k];
    return { frame, role, shape, visible, color, matrix: visible ? (mesh.getMatrixAt(k, m), m.toArray()) : null };
  });
}
