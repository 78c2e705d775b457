# The same pyramid built the other way: from P3 to P1, the middle from Q2 to Q1.
moves:
  - {object: green,   to: P3}
  - {object: yellow,  to: P2}
  - {object: red,     to: P1}
  - {object: blue,    to: Q2, on: [yellow, green]}
  - {object: cyan,    to: Q1, on: [red, yellow]}
  - {object: magenta, to: P2, on: [cyan, blue]}
