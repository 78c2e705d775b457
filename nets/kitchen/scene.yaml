# A kitchen tabletop: two cups and a block to be put away into a tray and a bowl, one cup
# starting on its side. Robot at the origin looking along +x: its left (L) is +y.
petrictl_scene: 1
name: kitchen
description: Cups and a block put away - the red cup and the block into the tray at R, the blue cup into the bowl at L.
seed: 7
table_height: 0.0
time_step: 0.008333333333333333
objects:
  tray:  {shape: tray, colour: orange, inner: [0.20, 0.12], wall_height: 0.03,
          wall_thickness: 0.006, mass: 0.3, start: {at: R}}
  bowl:  {shape: bowl, colour: purple, inner: 0.10, wall_height: 0.035,
          wall_thickness: 0.006, mass: 0.3, start: {at: L}}
  red:   {shape: cylinder, colour: red, radius: 0.022, height: 0.07, mass: 0.08,
          start: {at: CL}}
  blue:  {shape: cylinder, colour: blue, radius: 0.022, height: 0.07, mass: 0.08,
          start: {at: CR, pose: lying}}
  green: {colour: green, size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: C}}
regions:
  L:  {center: [0.50,  0.28], radius: 0.08}
  CL: {center: [0.55,  0.10], radius: 0.04}
  C:  {center: [0.45,  0.00], radius: 0.04}
  CR: {center: [0.55, -0.10], radius: 0.04}
  R:  {center: [0.50, -0.28], radius: 0.08}
camera: {eye: [1.10, 0.0, 0.80], target: [0.50, 0.0, 0.02], up: [0, 0, 1], fov: 50,
         width: 320, height: 240, near: 0.05, far: 3.0, fps: 30}
robot: {urdf: franka_panda/panda.urdf, base: [0, 0, 0]}
goal:
  red:   {at: R, in: tray}
  green: {at: R, in: tray}
  blue:  {at: L, in: bowl}
