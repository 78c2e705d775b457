# Faults of the align cell (docs/formats.md, "Fault models"): one per episode, at one of
# the actions. Used by: petrictl campaign nets/suite/align/net.yaml --scene
# nets/suite/align/scene.yaml --faults nets/suite/align/faults.yaml -o DIR
petrictl_faults: 1
name: align faults
faults_per_episode: 1
actions: [1, 2]
kinds:
  # the robot puts the box down off the corner or turned (the pose goal's two halves)
  - {kind: misplace, weight: 4, offset: [-0.04, 0.04], yaw: [-25, 25]}
  # the grasp slips during the carry
  - {kind: slip, weight: 1}
  # the person moves the box to another of its states in the net
  - {kind: move-known, weight: 1, when: [before, after]}
  # the person leaves the box off its region (an unknown state)
  - {kind: move-off, weight: 1, distance: [0.10, 0.14], when: [before]}
  # the box falls from the gripper part way through the carry
  - {kind: drop, weight: 1, at: [0.3, 0.8]}
  # the failures of the robot's own action AHA names (docs/formats.md, "Fault models"):
  # the hand closes beside the box (no grasp)
  - {kind: miss, weight: 1}
  # the action is not done but reported done (wrong sequence; with one object and two
  # actions at most there is no other object to take and no other order to swap in)
  - {kind: skip, weight: 1}
  # the box is put down at the corner but turned (rotation)
  - {kind: rotate, weight: 1, yaw: [15, 25]}
  # the box is put down at the yaw it was taken at, 30 degrees off (no rotation)
  - {kind: no-rotate, weight: 1}
