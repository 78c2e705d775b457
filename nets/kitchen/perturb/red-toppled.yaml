# A toppled cup: just after t1 the person knocks the red cup over in the tray. The net knows
# no such state: teach the correction with --teach nets/kitchen/demos/fix-red.yaml (the
# person stands it up in the tray).
perturbations:
  - {when: after, action: t1, knock: {object: red, push: 1.0, toward: 0}}
