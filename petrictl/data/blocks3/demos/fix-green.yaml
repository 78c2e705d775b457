# The paper's unknown error (VI-B). Setup (not recorded): the task done, but green put down
# misaligned, resting on red only. Recorded: the person sets green right, at C on red and blue.
setup:
  - {object: red, to: CR}
  - {object: blue, to: CL}
  - {object: green, to: CR, on: [red], offset: [0.0, 0.0], yaw: 15}
moves:
  - {object: green, to: C, on: [blue, red]}
