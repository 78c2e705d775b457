# VI-A: just after t1 the person moves blue to CL: the outcome is mu4. The robot replans t3.
perturbations:
  - {when: after, action: t1, move: [{object: blue, to: CL}]}
