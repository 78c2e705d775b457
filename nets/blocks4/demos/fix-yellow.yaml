# The correction of perturb/yellow-off.yaml: yellow back to F. Setup (not recorded; a taught
# run starts from the state the robot sees instead): red at CR, yellow off F.
setup:
  - {object: red, to: CR}
  - {object: yellow, to: F, offset: [0.0, 0.15]}
moves:
  - {object: yellow, to: F}
