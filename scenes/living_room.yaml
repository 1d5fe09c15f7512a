# A living room with furniture and things in and on it. Lengths in metres, angles in
# degrees. It uses every way a scene file can write a rotation, to show them side by
# side; each says the same kind of thing: the child's pose in its parent.
#
# Worked by hand (tests/test_scene_examples.py): the table stands at (2, 1.5) turned
# 90 degrees about z, its top is 0.75 up, and the cup is at (0.3, 0.1) on the top,
# turned 45 degrees more. So the cup is at (2 - 0.1, 1.5 + 0.3, 0.75) = (1.9, 1.8, 0.75)
# in the room, turned 135 degrees about z.
frametree: 1
units: {angle: deg, length: m}

frames:
  room: {}

  # --- the table and what is on it -------------------------------------------
  table:
    parent: room
    translation: [2.0, 1.5, 0]
    rotation: {axis: [0, 0, 1], angle: 90}
    metadata: {mesh: furniture/table.glb, material: oak}
  table_top:
    parent: table
    translation: [0, 0, 0.75]
  cup:
    parent: table_top
    translation: [0.3, 0.1, 0]
    rotation: {axis: [0, 0, 1], angle: 45}
    metadata: {mesh: props/cup.glb, contents: tea}
  teapot:
    parent: table_top
    translation: [-0.2, 0.05, 0]
    rotation: {euler: [0, 0, -30], sequence: xyz}

  # --- seating ------------------------------------------------------------------
  # A 3x3 rotation matrix: turned 180 degrees about z, facing the table.
  sofa:
    parent: room
    translation: [2.0, 3.4, 0]
    rotation:
      matrix:
        - [-1, 0, 0]
        - [0, -1, 0]
        - [0, 0, 1]
  cushion:
    parent: sofa
    translation: [0.4, 0.1, 0.45]
    rotation: {rpy: [0, -10, 5]}   # slumped
  armchair:
    parent: room
    translation: [3.6, 2.2, 0]
    rotation: {euler: [-120, 0, 0], sequence: ZYX}   # yaw first, about moving axes

  # --- the bookshelf: shelves inside it, books on the shelves ---------------------
  bookshelf:
    parent: room
    translation: [0.2, 0.5, 0]
    rotation: {w: 0.7071068, x: 0, y: 0, z: 0.7071068}   # 90 deg about z, as w/x/y/z
  shelf_1:
    parent: bookshelf
    translation: [0, 0, 0.4]
  shelf_2:
    parent: bookshelf
    translation: [0, 0, 0.8]
  book_atlas:
    parent: shelf_1
    translation: [-0.3, 0, 0.15]
  book_leaning:
    parent: shelf_2
    translation: [0.1, 0, 0.12]
    rotation: {xyzw: [0.0, 0.1305262, 0.0, 0.9914449]}   # 15 deg about y, ROS order

  # --- the desk, its drawer, a box in the drawer, a ring in the box ---------------
  desk:
    parent: room
    translation: [4.5, 0.4, 0]
    rotation: {wxyz: [0.9659258, 0, 0, -0.2588190]}   # -30 deg about z
  drawer:
    parent: desk
    translation: [0.2, -0.25, 0.6]
    metadata: {open: false}
  jewellery_box:
    parent: drawer
    translation: [0.05, 0.1, 0.02]
  ring:
    parent: jewellery_box
    translation: [0, 0, 0.03]
    rotation: {axis: [1, 0, 0], angle: 90}   # standing on its edge

  # --- walls and ceiling ---------------------------------------------------------
  # A picture, as a 4x4 homogeneous matrix: on the north wall, facing south.
  painting:
    parent: room
    matrix:
      - [-1, 0, 0, 2.5]
      - [0, -1, 0, 4.0]
      - [0, 0, 1, 1.6]
      - [0, 0, 0, 1]
  # A ceiling lamp, as a dual quaternion: not turned, at (2.5, 2.0, 2.5), so the dual
  # part is d = 1/2 t r = (0, 1.25, 1.0, 1.25).
  ceiling_lamp:
    parent: room
    dual_quaternion: {real: [1, 0, 0, 0], dual: [0, 1.25, 1.0, 1.25]}
  lamp_bulb:
    parent: ceiling_lamp
    translation: [0, 0, -0.3]
