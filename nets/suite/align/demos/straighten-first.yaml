# The box first squared up where it stands, then carried to the marked corner.
moves:
  - {object: box, to: S}
  - {object: box, to: K}
