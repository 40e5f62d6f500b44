name: y
duration: 2
vehicle: { initial: { position: [0, 0, 1] } }
operator: { model: script, script: [{ t: 0, acceleration: [1, 0, 0] }, { t: 0, acceleration: [0, 1, 0] }] }
obstacles:
  - { name: h, halfspaces: { A: [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]], b: [1, 1, 1, 1] } }
