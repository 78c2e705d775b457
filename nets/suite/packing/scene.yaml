# Packing boxes (Ravens "packing-boxes", re-described in README.md): boxes of different
# sizes packed into a bin. Here the bin is a tray and three boxes fill most of its length;
# where each goes in it is the robot's free-spot search. Robot at the origin looking
# along +x: its left is +y.
petrictl_scene: 1
name: packing
description: >-
  Three boxes of different sizes start on the table; goal all three packed in the tray
  at T, anywhere in it.
seed: 31
table_height: 0.0
# physics at 120 Hz, four steps a camera frame (as blocks3 and blocks4)
time_step: 0.008333333333333333
objects:
  tray:  {shape: tray, colour: purple, inner: [0.22, 0.12], wall_height: 0.03,
          wall_thickness: 0.006, mass: 0.4, start: {at: T}}
  long:  {colour: red,    size: [0.06, 0.04, 0.04], mass: 0.09, start: {at: S1}}
  wide:  {colour: yellow, size: [0.05, 0.05, 0.04], mass: 0.09, start: {at: S2}}
  small: {colour: blue,   size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: S3}}
regions:
  T:  {center: [0.50, -0.22], radius: 0.12}
  S1: {center: [0.42, 0.10], radius: 0.05}
  S2: {center: [0.56, 0.10], radius: 0.05}
  S3: {center: [0.49, 0.24], radius: 0.05}
camera: {eye: [1.10, 0.0, 0.80], target: [0.50, 0.0, 0.02], up: [0, 0, 1], fov: 50,
         width: 320, height: 240, near: 0.05, far: 3.0, fps: 30}
robot: {urdf: franka_panda/panda.urdf, base: [0, 0, 0]}
goal:
  long:  {at: T, in: tray}
  wide:  {at: T, in: tray}
  small: {at: T, in: tray}
