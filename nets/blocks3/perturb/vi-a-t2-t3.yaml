# VI-A: known errors after t2 (blue back at L: mu2) and again after t3 (green back at R: mu4).
# The robot replans t2 t3, then t3.
perturbations:
  - {when: after, action: t2, move: [{object: blue, to: L}]}
  - {when: after, action: t3, move: [{object: green, to: R}]}
