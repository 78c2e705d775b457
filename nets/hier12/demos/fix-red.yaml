# The correction of perturb/red-off.yaml: red back to SM. Setup (not recorded; a taught run
# starts from the state the robot sees instead): red off SM.
setup:
  - {object: red, to: SM, offset: [0.0, 0.12]}
moves:
  - {object: red, to: SM}
