# A six-joint industrial arm on a table, with a gripper and a wrist camera.
#
# Written the way URDF files write joint origins: xyz in metres, rpy in radians about
# fixed axes x, y, z (R = Rz(yaw) Ry(pitch) Rx(roll)). Each frame is the child link's
# pose in its parent, at the joint angles below (a static snapshot):
#   q1 = +90 deg (shoulder pan, about z)    q2 = +90 deg (shoulder lift, about y)
#   q3 = -90 deg (elbow, about y)           q4 = 0 (wrist 1)
#   q5 = +90 deg (wrist 2, about z)         q6 = 0 (wrist 3)
# 1.5707963 is pi/2 to 7 decimals, as URDF exports usually print it.
#
# Where the gripper tip ends up (worked by hand in tests/test_scene_examples.py):
#   tip in world = (-0.11, 0.195, 1.532), pointing along world -y.
frametree: 1
units: {angle: rad, length: m}

frames:
  world: {}

  # The robot stands on a table 0.8 m high.
  base_link:
    parent: world
    translation: [0, 0, 0.8]

  shoulder_link:        # joint 1 (shoulder pan)
    parent: base_link
    translation: [0, 0, 0.15]
    rotation: {rpy: [0, 0, 1.5707963]}

  upper_arm_link:       # joint 2 (shoulder lift)
    parent: shoulder_link
    translation: [0, 0, 0.10]
    rotation: {rpy: [0, 1.5707963, 0]}

  forearm_link:         # joint 3 (elbow)
    parent: upper_arm_link
    translation: [0, 0, 0.425]
    rotation: {rpy: [0, -1.5707963, 0]}

  wrist_1_link:         # joint 4
    parent: forearm_link
    translation: [0, 0, 0.392]
    rotation: {rpy: [0, 0, 0]}

  wrist_2_link:         # joint 5
    parent: wrist_1_link
    translation: [0, 0.11, 0]
    rotation: {rpy: [0, 0, 1.5707963]}

  wrist_3_link:         # joint 6
    parent: wrist_2_link
    translation: [0, 0, 0.09]
    rotation: {rpy: [0, 0, 0]}

  # The tool flange: z out of the flange face.
  tool0:
    parent: wrist_3_link
    translation: [0, 0.08, 0]
    rotation: {rpy: [-1.5707963, 0, 0]}

  # A parallel gripper; its tip is 15 cm out along the flange's z.
  gripper_tip:
    parent: tool0
    translation: [0, 0, 0.15]
    metadata: {tool: parallel_gripper, payload_kg: 2.5}

  # A wrist camera, tilted 15 degrees (0.2618 rad) towards the tool.
  camera_link:
    parent: wrist_3_link
    translation: [0.05, 0, 0.04]
    rotation: {rpy: [0, 0.2618, 0]}
    metadata: {model: D435, fps: 30}

  # The optical frame (REP 103): z forward, x right, y down.
  camera_optical_frame:
    parent: camera_link
    rotation: {rpy: [-1.5707963, 0, -1.5707963]}
