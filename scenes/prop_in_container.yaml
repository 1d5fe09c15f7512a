# The seed example: a prop inside a container, inside a scene.
#
# Each frame stores its pose in its parent (tf_parent_child), so a point written in
# the child's coordinates maps to the parent's. Composition is parent-first:
#   tf_scene_prop = tf_scene_container * tf_container_prop
#
# The container is turned +30 degrees about y; the prop sits 100 units along the
# container's z axis. Rotating (0, 0, 100) by +30 degrees about y gives the prop's
# place in the scene:
#   (100 sin 30, 0, 100 cos 30) = (50, 0, 86.6)
# (The seed page multiplies child-first and gets (-50, 0, 86.6); see the README.)
frametree: 1
units: {angle: deg, length: cm}

frames:
  # The world: a root, with no parent and no pose.
  scene: {}

  # Turned +30 degrees about the scene's y axis, not moved.
  container:
    parent: scene
    rotation: {axis: [0, 1, 0], angle: 30}

  # 100 along the container's own z axis, not turned.
  prop:
    parent: container
    translation: [0, 0, 100]
