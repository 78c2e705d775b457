# The first layer cell by cell from G1 to G4, then the second layer, G1 first.
moves:
  - {object: red,     to: G1, in: tray}
  - {object: yellow,  to: G2, in: tray}
  - {object: green,   to: G3, in: tray}
  - {object: blue,    to: G4, in: tray}
  - {object: cyan,    to: G1, on: [red], in: tray}
  - {object: magenta, to: G2, on: [yellow], in: tray}
