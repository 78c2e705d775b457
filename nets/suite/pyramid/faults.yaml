# Faults of the pyramid cell (docs/formats.md, "Fault models"): one or two per episode, at
# one of the six actions. Used by: petrictl campaign nets/suite/pyramid/net.yaml --scene
# nets/suite/pyramid/scene.yaml --faults nets/suite/pyramid/faults.yaml -o DIR
petrictl_faults: 1
name: pyramid faults
faults_per_episode: [1, 2]
actions: [1, 6]
kinds:
  # the robot puts the block down off target (small offsets: the rows leave 1 cm)
  - {kind: misplace, weight: 3, offset: [-0.03, 0.03], yaw: [-20, 20]}
  # the grasp slips during the carry
  - {kind: slip, weight: 1}
  # the person moves a block to another of its states in the net
  - {kind: move-known, weight: 2, when: [before, after]}
  # the person leaves a block off its region (an unknown state)
  - {kind: move-off, weight: 1, distance: [0.10, 0.14], when: [before]}
  # the block falls from the gripper part way through the carry
  - {kind: drop, weight: 1, at: [0.3, 0.8]}
  # the person's hand stays over a block while the robot looks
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
