# VI-A: just after t1 the person puts red back on green at R: the outcome is mu1.
# The robot replans t1 t2 t3.
perturbations:
  - {when: after, action: t1, move: [{object: red, to: R, on: [green]}]}
