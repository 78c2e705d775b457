# A mixed error: t2 puts green down on red but turned by 20 degrees (an outcome of t2), and
# just after it the person moves blue off its region (a disturbance of an object t2 does not
# touch). One lesson corrects both: --teach nets/blocks4/demos/fix-mixed.yaml.
perturbations:
  - {when: during, action: t2, misplace: {offset: [0.0, 0.0], yaw: 20}}
  - {when: after, action: t2, move: {object: blue, to: L, offset: [-0.12, -0.02]}}
