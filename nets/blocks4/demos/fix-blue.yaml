# The correction of perturb/blue-off-start.yaml: blue from the table straight to CL, where the
# task puts it next. Setup (not recorded): blue off L.
setup:
  - {object: blue, to: L, offset: [-0.12, -0.02]}
moves:
  - {object: blue, to: CL}
