# Towers of Hanoi (Ravens "towers-of-hanoi", re-described in README.md): three blocks of
# decreasing size stacked at A, to be moved to C one at a time, never a larger block on a
# smaller one. The rule is written nowhere here; the demonstrations show it. Robot at the
# origin looking along +x: its left is +y, so A is on its left and C on its right.
petrictl_scene: 1
name: hanoi
description: >-
  Large, medium and small stacked at A; goal the same stack at C, moved one block at a
  time over A, B and C.
seed: 27
table_height: 0.0
# physics at 120 Hz, four steps a camera frame (as blocks3 and blocks4)
time_step: 0.008333333333333333
objects:
  large:  {colour: blue,  size: [0.065, 0.065, 0.065], mass: 0.12, start: {at: A}}
  medium: {colour: green, size: [0.052, 0.052, 0.052], mass: 0.10, start: {at: A, on: [large]}}
  small:  {colour: red,   size: [0.04, 0.04, 0.04],    mass: 0.08, start: {at: A, on: [medium]}}
regions:
  A: {center: [0.50,  0.20], radius: 0.05}
  B: {center: [0.50,  0.00], radius: 0.05}
  C: {center: [0.50, -0.20], radius: 0.05}
camera: {eye: [1.10, 0.0, 0.80], target: [0.50, 0.0, 0.02], up: [0, 0, 1], fov: 55,
         width: 320, height: 240, near: 0.05, far: 3.0, fps: 30}
robot: {urdf: franka_panda/panda.urdf, base: [0, 0, 0]}
goal:
  large:  {at: C}
  medium: {at: C, on: [large]}
  small:  {at: C, on: [medium]}
