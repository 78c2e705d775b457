# Test net: loop-base extended with an outcome of to_b (the part is dropped on the floor)
# and a recovery that puts it at B... but only once: the recovery moves it to a "parked"
# state from which neither action fires again, so to_b and to_a drop from L4 (rule 2),
# and the goal is no longer reachable from "parked" (rule 4).
petrictl: 1
name: loop-dropped
places:
  a: {name: part at A, state: {object: part, at: A}, tokens: 1}
  b: {name: part at B, state: {object: part, at: B}}
  floor: {name: part on the floor, state: {object: part, at: floor}}
  parked: {name: part parked, state: {object: part, at: P}}
transitions:
  to_b: {action: {object: part, to: B}, in: [a], out: [b]}
  to_a: {action: {object: part, to: A}, in: [b], out: [a]}
  drop: {kind: outcome, outcome_of: to_b, in: [a], out: [floor]}
  pick: {kind: recovery, action: {object: part, to: P}, in: [floor], out: [parked]}
markings:
  goal: [b]
