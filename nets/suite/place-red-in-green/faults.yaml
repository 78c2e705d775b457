# Faults of place-red-in-green (docs/formats.md, "Fault models"): one or two per episode,
# at its one action. Used by: petrictl campaign nets/suite/place-red-in-green/net.yaml
# --scene nets/suite/place-red-in-green/scene.yaml
# --faults nets/suite/place-red-in-green/faults.yaml -o DIR
petrictl_faults: 1
name: place-red-in-green faults
faults_per_episode: [1, 2]
actions: [1, 1]
kinds:
  # the robot puts the block down off target (beside the bowl, or on its rim)
  - {kind: misplace, weight: 3, offset: [-0.10, 0.10]}
  # the grasp slips during the carry
  - {kind: slip, weight: 1}
  # the grasp closes on air beside the block
  - {kind: miss, weight: 1}
  # the robot takes a distractor instead of the red block
  - {kind: wrong-object, weight: 2}
  # the person moves the red block to another of its states in the net (the red block
  # only, as said: a bowl with the block in it is not something the person carries)
  - {kind: move-known, weight: 2, when: [before, after], objects: [red]}
  # the person leaves the red block off its region (an unknown state)
  - {kind: move-off, weight: 1, distance: [0.10, 0.14], when: [after], objects: [red]}
  # the block falls from the gripper part way through the carry
  - {kind: drop, weight: 1, at: [0.3, 0.8]}
