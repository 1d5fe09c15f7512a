// Frames' geometry in the view: the snapshot's shapes (state.shapes, frame name -> list of
// shapes) made into three.js meshes by shapes.js, once per snapshot, and posed in the fixed
// frame after every change of the poses. `drawGeometry` is given the group to fill and
// `view.drawnPose(name)`, each frame's pose in the fixed frame (a THREE.Matrix4, or null for
// a frame not drawn: its shapes are hidden too). Visual and collision shapes are shown by
// their toggles (state.show.visual, state.show.collision).

import { buildShapes, placeShapes } from "./shapes.js";

const built = new WeakMap();  // group -> the state.shapes its meshes were made from

/** Draw each frame's geometry into `group` at `view.drawnPose(frame)`. */
export function drawGeometry(group, view) {
  const { state, drawnPose } = view;
  if (built.get(group) !== state.shapes) {
    buildShapes(group, state.shapes);
    built.set(group, state.shapes);
  }
  placeShapes(group, (frame) => drawnPose(frame) !== null, drawnPose, state.show);
}
