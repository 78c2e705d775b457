# VI-A: just after t1 the person finishes the task: the outcome is mu5. Nothing is left to do.
perturbations:
  - when: after
    action: t1
    move:
      - {object: blue, to: CL}
      - {object: green, to: C, on: [blue, red]}
