# The robot puts yellow down turned by 30 degrees: an unknown state.
perturbations:
  - {when: during, action: t2, misplace: {yaw: 30}}
