# The same task with the first two moves in the other order (the paper's t2 t1 t3).
moves:
  - {object: blue, to: CL}
  - {object: red, to: CR}
  - {object: green, to: C, on: [blue, red]}
