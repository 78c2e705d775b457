# A task of four blocks (issue 11's example): two stacks built side by side. Robot at the
# origin looking along +x: its left (L) is +y. N is near the robot, F far from it.
petrictl_scene: 1
name: blocks4
description: >-
  Red at R, green at N, blue at L, yellow at F; goal green on red at CR and yellow on blue
  at CL.
seed: 11
table_height: 0.0
# physics at 120 Hz, four steps a camera frame: the blocks rest, stack and ride in the
# gripper as at 240 Hz (the campaign's episodes end alike) in half the steps
time_step: 0.008333333333333333
objects:
  red:    {colour: red,    size: [0.05, 0.05, 0.05], mass: 0.10, start: {at: R}}
  green:  {colour: green,  size: [0.05, 0.05, 0.04], mass: 0.10, start: {at: N}}
  blue:   {colour: blue,   size: [0.05, 0.05, 0.05], mass: 0.10, start: {at: L}}
  yellow: {colour: yellow, size: [0.05, 0.05, 0.04], mass: 0.10, start: {at: F}}
regions:
  L:  {center: [0.50,  0.30], radius: 0.06}
  CL: {center: [0.50,  0.10], radius: 0.04}
  N:  {center: [0.38,  0.00], radius: 0.04}
  F:  {center: [0.62,  0.00], radius: 0.04}
  CR: {center: [0.50, -0.10], radius: 0.04}
  R:  {center: [0.50, -0.30], radius: 0.06}
camera: {eye: [1.10, 0.0, 0.80], target: [0.50, 0.0, 0.02], up: [0, 0, 1], fov: 55,
         width: 320, height: 240, near: 0.05, far: 3.0, fps: 30}
robot: {urdf: franka_panda/panda.urdf, base: [0, 0, 0]}
goal:
  red:    {at: CR}
  green:  {at: CR, on: [red]}
  blue:   {at: CL}
  yellow: {at: CL, on: [blue]}
