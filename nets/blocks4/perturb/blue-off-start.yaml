# An unknown state before the first action: blue lies on the table outside every region
# (the person left it there). Teach with --teach nets/blocks4/demos/fix-blue.yaml, which puts
# blue straight where it belongs next (CL), not back at L.
perturbations:
  - {when: before, move: {object: blue, to: L, offset: [-0.12, -0.02]}}
