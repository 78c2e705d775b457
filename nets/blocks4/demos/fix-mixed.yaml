# The correction of perturb/mixed.yaml: red to CR where t1 should have put it, and blue
# straight to CL, where the task puts it next. Setup (not recorded): red short of CR, blue
# off L.
setup:
  - {object: red, to: CR, offset: [0.0, -0.09]}
  - {object: blue, to: L, offset: [-0.12, -0.02]}
moves:
  - {object: red, to: CR}
  - {object: blue, to: CL}
