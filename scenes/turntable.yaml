# A turntable on a stand turns a quarter turn in two seconds, with a cup on its rim.
# Lengths in metres, angles in degrees, times in seconds.
#
# Worked by hand (tests/test_moving_scenes.py): at t = 1 the platter has turned 45
# degrees, so the cup, 0.3 out on the rim, is at (0.3 cos 45, 0.3 sin 45, 0.8) =
# (0.212132, 0.212132, 0.8) in the room. The two markers are the cup's path keyframed
# directly in the stand's frame: with linear interpolation the marker cuts the chord,
# (0.15, 0.15) at t = 1, 0.212 from the axis; with sclerp it stays on the arc, 0.3 out.
frametree: 1
units: {angle: deg, length: m}

frames:
  room: {}
  stand:
    parent: room
    translation: [0, 0, 0.8]
  platter:
    parent: stand
    keyframes:                 # interpolation: linear, the default (tf2's)
      - {t: 0, rotation: {axis: [0, 0, 1], angle: 0}}
      - {t: 2, rotation: {axis: [0, 0, 1], angle: 90}}
  cup:
    parent: platter
    translation: [0.3, 0, 0]   # on the rim

  # --- the cup's path keyframed on its own, two ways ---------------------------
  marker_linear:
    parent: stand
    interpolation: linear
    keyframes:
      - {t: 0, translation: [0.3, 0, 0]}
      - {t: 2, translation: [0, 0.3, 0], rotation: {axis: [0, 0, 1], angle: 90}}
  marker_sclerp:
    parent: stand
    interpolation: sclerp
    keyframes:
      - {t: 0, translation: [0.3, 0, 0]}
      - {t: 2, translation: [0, 0.3, 0], rotation: {axis: [0, 0, 1], angle: 90}}
