# The swap alone: red and yellow change stacks, through SM.
moves:
  - {object: red, to: SM}
  - {object: yellow, to: SN, on: [orange]}
  - {object: red, to: SF, on: [blue]}
