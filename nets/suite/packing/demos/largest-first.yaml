# The largest box first, then the next, the smallest last: each where it fits.
moves:
  - {object: long,  to: T, in: tray}
  - {object: wide,  to: T, in: tray}
  - {object: small, to: T, in: tray}
