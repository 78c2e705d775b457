# The same pallet the other way round: the first layer from G4 to G1, then the second
# layer, G2 first.
moves:
  - {object: blue,    to: G4, in: tray}
  - {object: green,   to: G3, in: tray}
  - {object: yellow,  to: G2, in: tray}
  - {object: red,     to: G1, in: tray}
  - {object: magenta, to: G2, on: [yellow], in: tray}
  - {object: cyan,    to: G1, on: [red], in: tray}
