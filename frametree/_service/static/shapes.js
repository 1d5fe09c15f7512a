// The frames' shapes in the viewer. The snapshot gives a frame's geometry: each shape's kind
// (box, cylinder, sphere, mesh), size, role, origin in the frame (translation, rotation
// [w, x, y, z]) and colour (rgba, or null). Boxes, cylinders and spheres become one three.js
// mesh each: visual ones shaded in their colours (grey without one), collision ones orange
// wire frames; mesh files are not drawn yet. A cylinder is about z (URDF's), which three.js
// makes about y: it is turned a quarter about x. Each mesh's matrix is its frame's pose in
// its root times its origin, set by placeShapes whenever the poses change.

import * as THREE from "three";

const COLLISION = new THREE.MeshBasicMaterial({ color: 0xff7f00, wireframe: true });
const NO_COLOR = [0.62, 0.62, 0.62, 1];
const CYLINDER_TO_Z = new THREE.Matrix4().makeRotationX(Math.PI / 2);

/** The light the shaded shapes need (lines and points ignore it). */
export function addLights(scene) {
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8a8a, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.4);
  sun.position.set(0.4, -0.6, 1);
  scene.add(sun);
}

function shapeGeometry(s) {
  if (s.shape === "box") return new THREE.BoxGeometry(...s.size);
  if (s.shape === "sphere") return new THREE.SphereGeometry(s.size[0], 24, 16);
  if (s.shape === "cylinder") {
    return new THREE.CylinderGeometry(s.size[0], s.size[0], s.size[1], 24).applyMatrix4(CYLINDER_TO_Z);
  }
  return null;  // a mesh file
}

/** Fill `group` with a mesh per drawable shape of `shapes` (frame name -> list of shapes). */
export function buildShapes(group, shapes) {
  for (const mesh of group.children) {
    mesh.geometry.dispose();
    if (mesh.material !== COLLISION) mesh.material.dispose();
  }
  group.clear();
  for (const [frame, list] of shapes) {
    for (const s of list) {
      const geometry = shapeGeometry(s);
      if (geometry === null) continue;
      let material = COLLISION;
      if (s.role === "visual") {
        const [r, g, b, a] = s.rgba || NO_COLOR;
        material = new THREE.MeshLambertMaterial({ color: new THREE.Color(r, g, b), transparent: a < 1, opacity: a });
      }
      const mesh = new THREE.Mesh(geometry, material);
      const [w, x, y, z] = s.rotation;
      mesh.userData = { frame, role: s.role, shape: s.shape, local: new THREE.Matrix4().compose(
        new THREE.Vector3(...s.translation), new THREE.Quaternion(x, y, z, w), new THREE.Vector3(1, 1, 1)) };
      mesh.matrixAutoUpdate = false;
      group.add(mesh);
    }
  }
}

/** Pose every mesh of `group` in its frame (`worldOf(frame)`: a Matrix4), shown when its frame
 * is there (`has(frame)`) and its role is on in `show`. */
export function placeShapes(group, has, worldOf, show) {
  for (const mesh of group.children) {
    const { frame, role, local } = mesh.userData;
    mesh.visible = has(frame) && show[role];
    if (mesh.visible) mesh.matrix.multiplyMatrices(worldOf(frame), local);
    mesh.matrixWorldNeedsUpdate = true;
  }
}

/** One drawn mesh, for tests: {frame, role, shape, visible, color [r, g, b] | null (a wire frame)}. */
export function shapeInfo(mesh) {
  const { frame, role, shape } = mesh.userData;
  return { frame, role, shape, visible: mesh.visible, color: mesh.material === COLLISION ? null : mesh.material.color.toArray() };
}
