# A deliberately bad correction of the paper's unknown error (VI-B), for the recovery check.
# Setup (not recorded): as fix-green, green put down misaligned on red only after t3.
# Recorded: the person moves blue back to L instead of setting green right. Every object ends
# in a known place, yet from there the goal cannot be reached: `learn --extend` must refuse it
# (the "option to complete" rule, with a witness).
setup:
  - {object: red, to: CR}
  - {object: blue, to: CL}
  - {object: green, to: CR, on: [red], offset: [0.0, 0.0], yaw: 15}
moves:
  - {object: blue, to: L}
