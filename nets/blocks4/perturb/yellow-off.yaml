# A disturbance of an object the robot is not handling: just after t1 (red to CR) the person
# moves yellow off its region F, onto the table between the regions. The net knows no such
# state: teach the correction with --teach nets/blocks4/demos/fix-yellow.yaml.
perturbations:
  - {when: after, action: t1, move: {object: yellow, to: F, offset: [0.0, 0.15]}}
