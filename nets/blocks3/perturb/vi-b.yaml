# VI-B: the robot puts green down misaligned: 6 cm towards R (resting on red only) and turned
# 15 degrees. An unknown state: teach the correction with --teach nets/blocks3/demos/fix-green.yaml.
perturbations:
  - {when: during, action: t3, misplace: {offset: [0.0, -0.06], yaw: 15}}
