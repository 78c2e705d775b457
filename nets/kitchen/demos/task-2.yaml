# The same task in another order: the blue cup into the bowl first, then the block and the
# red cup into the tray.
moves:
  - {object: blue, to: L, in: bowl, pose: lying}
  - {object: green, to: R, in: tray}
  - {object: red, to: R, in: tray}
