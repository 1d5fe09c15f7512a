// Frames' geometry in the view: the snapshot's shapes (state.shapes, frame name -> list of
// shapes) made into three.js objects once per snapshot, primitives by shapes.js and mesh
// files by meshes.js (read as they arrive: `view.loaded()` is called to draw each), and
// posed in the fixed frame after every change of the poses. `drawGeometry` is given the
// group to fill and `view.drawnPose(name)`, each frame's pose in the fixed frame (a
// THREE.Matrix4, or null for a frame not drawn: its shapes are hidden too). Visual and
// collision shapes are shown by their toggles (state.show.visual, state.show.collision).

import * as THREE from "three";

import { buildMeshes, meshInfo, placeMeshes } from "./meshes.js";
import { buildShapes, placeShapes, shapeInfo } from "./shapes.js";

const parts = new WeakMap();  // group -> {shapes, meshes: its two groups, from: the state.shapes they hold}

function partsOf(group) {
  if (!parts.has(group)) {
    const part = { shapes: new THREE.Group(), meshes: new THREE.Group(), from: null };
    group.add(part.shapes, part.meshes);
    parts.set(group, part);
  }
  return parts.get(group);
}

/** Draw each frame's geometry into `group` at `view.drawnPose(frame)`. */
export function drawGeometry(group, view) {
  const { state, drawnPose, loaded } = view;
  const part = partsOf(group);
  if (part.from !== state.shapes) {
    buildShapes(part.shapes, state.shapes);
    buildMeshes(part.meshes, state.shapes, loaded);
    part.from = state.shapes;
  }
  const has = (frame) => drawnPose(frame) !== null;
  placeShapes(part.shapes, has, drawnPose, state.show);
  placeMeshes(part.meshes, has, drawnPose, state.show);
}

/** Whether `group` holds any shape (drawn or not). */
export function hasGeometry(group) {
  const part = partsOf(group);
  return part.shapes.children.length + part.meshes.children.length > 0;
}

/** The box around the shapes shown in `group`, or null if none is. */
export function shownBox(group) {
  const part = partsOf(group);
  const shown = [...part.shapes.children, ...part.meshes.children].filter((o) => o.visible);
  if (shown.length === 0) return null;
  group.updateMatrixWorld(true);
  return shown.reduce((box, o) => box.union(new THREE.Box3().setFromObject(o)), new THREE.Box3());
}

/** Every shape in `group`, for tests: primitives as shapeInfo (shapes.js), then meshes as meshInfo (meshes.js). */
export function geometryInfo(group) {
  const part = partsOf(group);
  return [...part.shapes.children.flatMap(shapeInfo), ...meshInfo(part.meshes)];
}
