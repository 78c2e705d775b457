# A mixed error: t1 puts red down 9 cm short of CR, on the table outside every region (an
# outcome of t1), and just after it the person moves blue off its region (a disturbance of
# an object t1 does not touch). One lesson corrects both:
# --teach nets/blocks4/demos/fix-mixed.yaml.
perturbations:
  - {when: during, action: t1, misplace: {offset: [0.0, -0.09]}}
  - {when: after, action: t1, move: {object: blue, to: L, offset: [-0.12, -0.02]}}
