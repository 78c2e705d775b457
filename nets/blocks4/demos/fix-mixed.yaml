# The correction of perturb/mixed.yaml: green set square on red, blue back to L. Setup (not
# recorded): red at CR, green turned on it, blue off L.
setup:
  - {object: red, to: CR}
  - {object: green, to: CR, on: [red], yaw: 20}
  - {object: blue, to: L, offset: [-0.12, -0.02]}
moves:
  - {object: green, to: CR, on: [red]}
  - {object: blue, to: L}
