# Setup (not recorded): the tower with yellow turned. Recorded: the person turns it straight.
setup:
  - {object: blue, to: C}
  - {object: yellow, to: C, on: [blue], yaw: 30}
moves:
  - {object: yellow, to: C, on: [blue]}
