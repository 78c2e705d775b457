# The grasp of the first action slips during the carry: red drops where it happens to be.
perturbations:
  - {when: during, action: 1, slip: true}
