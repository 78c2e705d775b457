# Test net: a robot that moves a part back and forth between two stations; both actions
# are live (L4), goal: the part at B.
petrictl: 1
name: loop-base
places:
  a: {name: part at A, state: {object: part, at: A}, tokens: 1}
  b: {name: part at B, state: {object: part, at: B}}
transitions:
  to_b: {action: {object: part, to: B}, in: [a], out: [b]}
  to_a: {action: {object: part, to: A}, in: [b], out: [a]}
markings:
  goal: [b]
