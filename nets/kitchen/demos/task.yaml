# The task as the person shows it: the red cup and the block into the tray, then the blue
# cup, lying on its side, into the bowl as it lies (the robot takes a lying cup across its
# middle and puts it down as it holds it; it stands one up only where a placement asks).
moves:
  - {object: red, to: R, in: tray}
  - {object: green, to: R, in: tray}
  - {object: blue, to: L, in: bowl, pose: lying}
