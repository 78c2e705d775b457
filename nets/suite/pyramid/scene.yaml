# A pyramid of six blocks (Ravens "stack-block-pyramid", re-described in README.md): three
# on the table side by side, two on them, one on top, each upper block resting on two
# supports. Robot at the origin looking along +x: its left is +y. The pyramid stands in a
# row along x at y = 0; the blocks start in two rows of three, nearer and further.
petrictl_scene: 1
name: pyramid
description: >-
  Six blocks start apart; goal red, yellow and green side by side at P1, P2 and P3, cyan
  on red and yellow at Q1, blue on yellow and green at Q2, magenta on cyan and blue.
seed: 28
table_height: 0.0
# physics at 120 Hz, four steps a camera frame (as blocks3 and blocks4)
time_step: 0.008333333333333333
objects:
  red:     {colour: red,     size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: S1}}
  yellow:  {colour: yellow,  size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: S2}}
  green:   {colour: green,   size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: S3}}
  cyan:    {colour: cyan,    size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: S4}}
  blue:    {colour: blue,    size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: S5}}
  magenta: {colour: magenta, size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: S6}}
# The pyramid's places: P1-P3 the bottom row (blocks 1 cm apart), Q1-Q2 the middle (each
# over two bottom blocks); the top block stands over P2, on cyan and blue. They are small
# (under 1 cm): the block goes to the centre, with no room to look for a freer spot. The
# row runs along x, across the robot's reach, so the fingers (closing along y) pass
# beside the neighbours; the camera looks at it from the robot's left.
regions:
  P1: {center: [0.450, 0.0], radius: 0.0099}
  Q1: {center: [0.475, 0.0], radius: 0.0099}
  P2: {center: [0.500, 0.0], radius: 0.0099}
  Q2: {center: [0.525, 0.0], radius: 0.0099}
  P3: {center: [0.550, 0.0], radius: 0.0099}
  S1: {center: [0.30, -0.12], radius: 0.04}
  S2: {center: [0.30,  0.00], radius: 0.04}
  S3: {center: [0.30,  0.12], radius: 0.04}
  S4: {center: [0.70, -0.12], radius: 0.04}
  S5: {center: [0.70,  0.00], radius: 0.04}
  S6: {center: [0.70,  0.12], radius: 0.04}
camera: {eye: [0.50, 0.55, 0.45], target: [0.50, 0.0, 0.02], up: [0, 0, 1], fov: 55,
         width: 320, height: 240, near: 0.05, far: 3.0, fps: 30}
robot: {urdf: franka_panda/panda.urdf, base: [0, 0, 0]}
goal:
  red:     {at: P1}
  yellow:  {at: P2}
  green:   {at: P3}
  cyan:    {at: Q1, on: [red, yellow]}
  blue:    {at: Q2, on: [green, yellow]}
  magenta: {at: P2, on: [blue, cyan]}
