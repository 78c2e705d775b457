# An object taken out of its container: just after t2 the person takes the block out of the
# tray and leaves it on the table beside it, outside every region. Teach the correction with
# --teach nets/kitchen/demos/fix-green.yaml (the block back into the tray).
perturbations:
  - {when: after, action: t2, move: {object: green, to: R, offset: [-0.16, 0.0]}}
