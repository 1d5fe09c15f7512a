// The slot for frames' geometry (boxes, cylinders, spheres, meshes: issue 24). The tree
// holds none yet, so nothing is drawn; `drawGeometry` is called after every change of the
// poses with the group to fill (its children are drawn, shown by the "geometry" toggle)
// and `view.drawnPose(name)`, each frame's pose in the fixed frame (a THREE.Matrix4, or
// null for a frame not drawn).

/** Draw each frame's geometry into `group` at `view.drawnPose(frame)`. */
export function drawGeometry(group, view) {  // eslint-disable-line no-unused-vars
}
