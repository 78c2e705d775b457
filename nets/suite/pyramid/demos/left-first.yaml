# The pyramid built from the robot's right (P1) to its left: the bottom row, then the
# middle, then the top.
moves:
  - {object: red,     to: P1}
  - {object: yellow,  to: P2}
  - {object: green,   to: P3}
  - {object: cyan,    to: Q1, on: [red, yellow]}
  - {object: blue,    to: Q2, on: [yellow, green]}
  - {object: magenta, to: P2, on: [cyan, blue]}
