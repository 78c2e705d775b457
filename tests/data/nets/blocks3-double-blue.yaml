# Test net: a recovery that puts two tokens on p8 (blue under green twice): the safe
# base net stops being safe (rule 1) and blue's conservation law breaks (rule 5).
petrictl: 1
name: blocks3-double-blue
description: >-
  Three-block stacking: red starts on green at the right, blue at the left; red goes to the
  centre right, blue to the centre left beside it, and green on top of both at the centre.
places:
  p1: {name: red at R on green, state: {object: red, at: R, on: [green], under: []}}
  p2: {name: green at R under red, state: {object: green, at: R, on: [], under: [red]}}
  p3: {name: blue at L, state: {object: blue, at: L, on: [], under: []}}
  p4: {name: red at CR, state: {object: red, at: CR, on: [], under: []}}
  p5: {name: green at R, state: {object: green, at: R, on: [], under: []}}
  p6: {name: blue at CL, state: {object: blue, at: CL, on: [], under: []}}
  p7: {name: red at CR under green, state: {object: red, at: CR, on: [], under: [green]}}
  p8: {name: blue at CL under green, state: {object: blue, at: CL, on: [], under: [green]}}
  p9: {name: green at C on red and blue, state: {object: green, at: C, on: [blue, red], under: []}}
  p10: {name: green tilted at CR on red, state: {object: green, at: CR, on: [red], under: []}}
transitions:
  t1:
    name: move red to CR
    action: {object: red, motion: move, to: CR, on: []}
    in: [p1, p2]
    out: [p4, p5]
  t2:
    name: move blue to CL
    action: {object: blue, motion: move, to: CL, on: []}
    in: [p3]
    out: [p6]
  t3:
    name: move green to C on blue and red
    action: {object: green, motion: move, to: C, on: [blue, red]}
    in: [p4, p5, p6]
    out: [p7, p8, p9]
  t4:
    name: green lands tilted on red (outcome of t3)
    kind: outcome
    outcome_of: t3
    in: [p4, p5, p6]
    out: [p7, p6, p10]
  t5:
    name: tap green, doubling blue
    kind: recovery
    action: {object: green, motion: tap, to: C, on: [blue, red]}
    in: [p10, p6]
    out: [p9, p8, p8]
markings:
  initial: [p1, p2, p3]
  goal: [p7, p8, p9]
  mu1: [p1, p2, p3]
  mu2: [p3, p4, p5]
  mu3: [p1, p2, p6]
  mu4: [p4, p5, p6]
  mu5: [p7, p8, p9]
