# The whole task in one demonstration: the swap, then the tower, then the pyramid.
moves:
  - {object: red, to: SM}
  - {object: yellow, to: SN, on: [orange]}
  - {object: red, to: SF, on: [blue]}
  - {object: purple, to: TC}
  - {object: cyan, to: TC, on: [purple]}
  - {object: magenta, to: TC, on: [cyan]}
  - {object: grey, to: TC, on: [magenta]}
  - {object: lime, to: PCL}
  - {object: teal, to: PCR}
  - {object: brown, to: PC, on: [lime, teal]}
  - {object: navy, to: PC, on: [brown]}
