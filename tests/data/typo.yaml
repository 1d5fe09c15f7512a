# A scene file with four mistakes, for the README and the CLI tests.
frametree: 1
frames:
  scene: {}
  table:
    parent: scene
    translaton: [1, 0, 0]
  lamp:
    parent: tabel
    rotation: {wxyz: [0, 0, 0, 0]}
  shelf:
    parent: scene
    rotation: {rpy: [0, 0, 90], axis: [0, 0, 1]}
