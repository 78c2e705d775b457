# After the first action the person takes blue back to R: a known error (replan).
perturbations:
  - {when: after, action: 1, move: {object: blue, to: R}}
