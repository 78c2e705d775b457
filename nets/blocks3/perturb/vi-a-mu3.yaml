# VI-A: just after t1 the person puts red back and moves blue to CL: the outcome is mu3.
# The robot replans t1 t3.
perturbations:
  - when: after
    action: t1
    move:
      - {object: red, to: R, on: [green]}
      - {object: blue, to: CL}
