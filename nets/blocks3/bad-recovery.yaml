# A bad learned correction for the paper's Section VI-B error (docs example for `check`).
# t3 may leave green tilted on red (outcome t4, new place p10). The "recovery" t5 was
# demonstrated as lifting green back to the right, but it ends in known places that do not
# fit together: red stays "at CR under green" (p7) while green is "at R" (p5). From that
# marking (p5, p6, p7) nothing fires, so from the tilted marking (p6, p7, p10) the goal
# cannot be reached, and
#   petrictl check nets/blocks3/bad-recovery.yaml --against nets/blocks3/net.yaml
# refuses it by rule 4 (option to complete) with the witness t1 t2 t4. Each object still
# holds one token (rule 5 holds): the error is in where the correction ends, not in counts.
petrictl: 1
name: blocks3-bad-recovery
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
    name: lift green back to the right
    kind: recovery
    action: {object: green, motion: tap, to: C, on: [blue, red]}
    in: [p10, p6]
    out: [p5, p6]
markings:
  initial: [p1, p2, p3]
  goal: [p7, p8, p9]
  mu1: [p1, p2, p3]
  mu2: [p3, p4, p5]
  mu3: [p1, p2, p6]
  mu4: [p4, p5, p6]
  mu5: [p7, p8, p9]
