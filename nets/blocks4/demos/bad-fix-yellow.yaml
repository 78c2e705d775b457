# A deliberately bad correction of perturb/yellow-off.yaml, for the recovery check: the
# person puts red back at R instead of setting yellow right. Every changed object ends in a
# known place, yet yellow stays off its region and nothing the robot can do brings it back:
# the check refuses it (rule 4, option to complete, with the witness t1 and the disturbance).
setup:
  - {object: red, to: CR}
  - {object: yellow, to: F, offset: [0.0, 0.15]}
moves:
  - {object: red, to: R}
