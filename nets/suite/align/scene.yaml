# Align a box to a marked corner (Ravens "align-box-corner", re-described in README.md): a
# box starts turned; it must end with its corner at the marked corner K, its sides along
# the table's axes. Robot at the origin looking along +x: its left is +y.
petrictl_scene: 1
name: align
description: >-
  A box starts at S turned by 30 degrees; goal the box at the marked corner K, square to
  the table (not turned).
seed: 29
table_height: 0.0
# physics at 120 Hz, four steps a camera frame (as blocks3 and blocks4)
time_step: 0.008333333333333333
objects:
  # elongated, so its turn is seen in a plain video too (the bar rule of perception)
  box: {colour: orange, size: [0.05, 0.09, 0.04], mass: 0.12, start: {at: S, yaw: 30}}
# K is small: the box's centre within 1.5 cm of where its corner meets the mark's
regions:
  S: {center: [0.50, 0.20], radius: 0.05}
  K: {center: [0.50, -0.15], radius: 0.015}
camera: {eye: [1.10, 0.0, 0.80], target: [0.50, 0.0, 0.02], up: [0, 0, 1], fov: 55,
         width: 320, height: 240, near: 0.05, far: 3.0, fps: 30}
robot: {urdf: franka_panda/panda.urdf, base: [0, 0, 0]}
goal:
  box: {at: K}
