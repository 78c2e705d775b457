# The box straight to the marked corner, put down square to the table.
moves:
  - {object: box, to: K}
