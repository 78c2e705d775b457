# Test net: loop-base extended with a good recovery: the dropped part is picked up and
# put at B. Every rule holds; to_b and to_a stay L4 and the new transitions are L4 too.
petrictl: 1
name: loop-recovered
places:
  a: {name: part at A, state: {object: part, at: A}, tokens: 1}
  b: {name: part at B, state: {object: part, at: B}}
  floor: {name: part on the floor, state: {object: part, at: floor}}
transitions:
  to_b: {action: {object: part, to: B}, in: [a], out: [b]}
  to_a: {action: {object: part, to: A}, in: [b], out: [a]}
  drop: {kind: outcome, outcome_of: to_b, in: [a], out: [floor]}
  pick: {kind: recovery, action: {object: part, to: B}, in: [floor], out: [b]}
markings:
  goal: [b]
