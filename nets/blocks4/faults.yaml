# Faults of the four-block cell (docs/formats.md, "Fault models"): up to two per episode.
# Used by: petrictl campaign nets/blocks4/net.yaml --scene nets/blocks4/scene.yaml
# --faults nets/blocks4/faults.yaml -o DIR
petrictl_faults: 1
name: blocks4 faults
faults_per_episode: [1, 2]
actions: [1, 4]
kinds:
  - {kind: misplace, weight: 3, offset: [-0.09, 0.09], yaw: [-20, 20]}
  - {kind: slip, weight: 1}
  - {kind: move-known, weight: 2, when: [before, after]}
  - {kind: move-off, weight: 2, distance: [0.10, 0.15], when: [before, after]}
  - {kind: move-region, weight: 1, when: [after], objects: [yellow, blue]}
  - {kind: drop, weight: 1, at: [0.3, 0.8]}
  - {kind: knock-over, weight: 1, push: [0.5, 1.0], when: [after]}
  - {kind: occlude, weight: 1, looks: 1, when: [after]}
  # the failures of the robot's own action AHA names (docs/formats.md, "Fault models"):
  # the hand closes beside the block (no grasp)
  - {kind: miss, weight: 1}
  # another free block is taken and put at the action's target (wrong object)
  - {kind: wrong-object, weight: 1}
  # the action is not done but reported done, or the next one done first (wrong sequence)
  - {kind: skip, weight: 1}
  - {kind: reorder, weight: 1}
  # the block is put down on target but turned (rotation)
  - {kind: rotate, weight: 1, yaw: [15, 35]}
  # (no no-rotate: every block here starts square and is put down square, so a turn left
  # out changes nothing; the align task has it)
