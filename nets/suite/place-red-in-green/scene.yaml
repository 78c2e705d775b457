# Place red in green (Ravens "place-red-in-green", re-described in README.md): the red block
# into the green bowl, among distractors of other colours (a blue and a yellow block, a
# purple bowl) that stay where they are. Robot at the origin looking along +x: its left
# is +y.
petrictl_scene: 1
name: place-red-in-green
description: >-
  A red block, two distractor blocks (blue, yellow), a green bowl and a distractor purple
  bowl; goal the red block in the green bowl, the rest untouched.
seed: 29
table_height: 0.0
# physics at 120 Hz, four steps a camera frame (as blocks3 and blocks4)
time_step: 0.008333333333333333
objects:
  green:  {shape: bowl, colour: green, inner: 0.10, wall_height: 0.035,
           wall_thickness: 0.006, mass: 0.3, start: {at: G}}
  purple: {shape: bowl, colour: purple, inner: 0.10, wall_height: 0.035,
           wall_thickness: 0.006, mass: 0.3, start: {at: P}}
  red:    {colour: red,    size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: S1}}
  blue:   {colour: blue,   size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: S2}}
  yellow: {colour: yellow, size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: S3}}
regions:
  G:  {center: [0.50, -0.25], radius: 0.08}
  P:  {center: [0.50,  0.25], radius: 0.08}
  S1: {center: [0.55,  0.08], radius: 0.04}
  S2: {center: [0.45,  0.00], radius: 0.04}
  S3: {center: [0.55, -0.08], radius: 0.04}
camera: {eye: [1.10, 0.0, 0.80], target: [0.50, 0.0, 0.02], up: [0, 0, 1], fov: 50,
         width: 320, height: 240, near: 0.05, far: 3.0, fps: 30}
robot: {urdf: franka_panda/panda.urdf, base: [0, 0, 0]}
goal:
  red: {at: G, in: green}
