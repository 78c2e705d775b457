# The correction of perturb/red-toppled.yaml: the red cup stood up in the tray. Setup (not
# recorded; a taught run starts from the state the robot sees instead): red lying in the tray.
setup:
  - {object: red, to: R, in: tray, pose: lying}
moves:
  - {object: red, to: R, in: tray}
