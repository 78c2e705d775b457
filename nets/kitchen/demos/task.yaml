# The task as the person shows it: the red cup and the block into the tray, then the blue
# cup, lying on its side, into the bowl as it lies (the robot has no skill that stands a cup
# up: it puts a lying cup down as it holds it).
moves:
  - {object: red, to: R, in: tray}
  - {object: green, to: R, in: tray}
  - {object: blue, to: L, in: bowl, pose: lying}
