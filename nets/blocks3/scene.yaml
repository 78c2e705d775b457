# The paper's block-stacking setup (Chang & Kulic, Figure 2), in the simulated world.
# Robot at the origin looking along +x: its left (L) is +y. Regions are named as the robot sees them.
petrictl_scene: 1
name: blocks3
description: Blue at L, red on top of green at R; goal red at CR, blue at CL, green at C on both.
seed: 7
table_height: 0.0
# physics at 120 Hz, four steps a camera frame: the blocks rest, stack and ride in the
# gripper as at 240 Hz (the campaign's episodes end alike) in half the steps
time_step: 0.008333333333333333
objects:
  red:   {colour: red,   size: [0.05, 0.05, 0.05], mass: 0.10, start: {at: R, on: [green]}}
  green: {colour: green, size: [0.05, 0.16, 0.04], mass: 0.12, start: {at: R}}
  blue:  {colour: blue,  size: [0.05, 0.05, 0.05], mass: 0.10, start: {at: L}}
regions:
  L:  {center: [0.50,  0.30], radius: 0.08}
  CL: {center: [0.50,  0.06], radius: 0.03}
  C:  {center: [0.50,  0.00], radius: 0.03}
  CR: {center: [0.50, -0.06], radius: 0.03}
  R:  {center: [0.50, -0.30], radius: 0.08}
camera: {eye: [1.10, 0.0, 0.80], target: [0.50, 0.0, 0.02], up: [0, 0, 1], fov: 50,
         width: 320, height: 240, near: 0.05, far: 3.0, fps: 30}
# a camera on the hand (docs/formats.md): the run looks again from it at a block the scene
# camera cannot see or decide (a block under the bar)
robot: {urdf: franka_panda/panda.urdf, base: [0, 0, 0],
        wrist_camera: {fov: 58, width: 240, height: 180}}
goal:
  red:   {at: CR}
  blue:  {at: CL}
  green: {at: C, on: [blue, red]}
