# The tower alone: purple to TC, then cyan, magenta and grey on top, one on the other.
moves:
  - {object: purple, to: TC}
  - {object: cyan, to: TC, on: [purple]}
  - {object: magenta, to: TC, on: [cyan]}
  - {object: grey, to: TC, on: [magenta]}
