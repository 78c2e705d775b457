# The other way round: the smallest box first, the largest last.
moves:
  - {object: small, to: T, in: tray}
  - {object: wide,  to: T, in: tray}
  - {object: long,  to: T, in: tray}
