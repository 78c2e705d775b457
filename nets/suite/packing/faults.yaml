# Faults of the packing cell (docs/formats.md, "Fault models"): one or two per episode, at
# one of the three actions. Used by: petrictl campaign nets/suite/packing/net.yaml
# --scene nets/suite/packing/scene.yaml --faults nets/suite/packing/faults.yaml -o DIR
petrictl_faults: 1
name: packing faults
faults_per_episode: [1, 2]
actions: [1, 3]
kinds:
  # the robot puts the box down off target (beside the tray, or on its wall)
  - {kind: misplace, weight: 3, offset: [-0.10, 0.10], yaw: [-20, 20]}
  # the grasp slips during the carry
  - {kind: slip, weight: 1}
  # the grasp closes on air beside the box
  - {kind: miss, weight: 1}
  # another free box is taken and put at the action's target (wrong object)
  - {kind: wrong-object, weight: 1}
  # the person moves a box to another of its states in the net (a box only, as said: a
  # tray with boxes in it is not something the person carries)
  - {kind: move-known, weight: 2, when: [before, after], objects: [long, wide, small]}
  # the person leaves a box off its region (an unknown state)
  - {kind: move-off, weight: 1, distance: [0.10, 0.14], when: [after], objects: [long, wide, small]}
  # the box falls from the gripper part way through the carry
  - {kind: drop, weight: 1, at: [0.3, 0.8]}
  # two steps of the plan done the other way round
  - {kind: reorder, weight: 1}
