# The correction of perturb/green-out.yaml: the block back into the tray. Setup (not
# recorded; a taught run starts from the state the robot sees instead): red in the tray, the
# block on the table beside it.
setup:
  - {object: red, to: R, in: tray}
  - {object: green, to: R, offset: [-0.16, 0.0]}
moves:
  - {object: green, to: R, in: tray}
