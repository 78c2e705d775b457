# A known error: just after t2 the person takes the red cup out of the tray and puts it back
# where it started (CL). The net knows that state (the initial one): the robot replans and
# puts it into the tray again.
perturbations:
  - {when: after, action: t2, move: {object: red, to: CL}}
