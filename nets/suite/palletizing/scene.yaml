# Palletizing (Ravens "palletizing-boxes", re-described in README.md): boxes onto a pallet
# in a grid, layer by layer. Here a low-walled tray stands for the pallet: four boxes in
# its 2 x 2 grid (cells G1-G4, regions inside the tray), then a second layer of two, each
# on a box of the first. Robot at the origin looking along +x: its left is +y.
petrictl_scene: 1
name: palletizing
description: >-
  Six boxes start on the table on the robot's left; goal four in the tray's 2 x 2 grid
  (red G1, yellow G2, green G3, blue G4) and cyan on red, magenta on yellow above them.
seed: 30
table_height: 0.0
# physics at 120 Hz, four steps a camera frame (as blocks3 and blocks4)
time_step: 0.008333333333333333
objects:
  tray:    {shape: tray, colour: purple, inner: [0.13, 0.17], wall_height: 0.02,
            wall_thickness: 0.006, mass: 0.4, start: {at: T}}
  red:     {colour: red,     size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: S1}}
  yellow:  {colour: yellow,  size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: S2}}
  green:   {colour: green,   size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: S3}}
  blue:    {colour: blue,    size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: S4}}
  cyan:    {colour: cyan,    size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: S5}}
  magenta: {colour: magenta, size: [0.04, 0.04, 0.04], mass: 0.08, start: {at: S6}}
# The tray stands at T; its grid's cells are regions inside it, nearer each box's centre
# than T's (an object is at the region whose centre is nearest): 6 cm apart along x (the
# boxes 2 cm apart, so that an upper box's camera-seen footprint stays off its neighbour's
# support) and 7 cm along y (3 cm apart, and 3.5 cm from the walls: room for the
# fingers, which close along y). A box in the tray off every cell is "at T in tray".
regions:
  T:  {center: [0.52, -0.20], radius: 0.09}
  G1: {center: [0.49, -0.235], radius: 0.02}
  G2: {center: [0.55, -0.235], radius: 0.02}
  G3: {center: [0.49, -0.165], radius: 0.02}
  G4: {center: [0.55, -0.165], radius: 0.02}
  S1: {center: [0.42, 0.06], radius: 0.04}
  S2: {center: [0.42, 0.16], radius: 0.04}
  S3: {center: [0.42, 0.26], radius: 0.04}
  S4: {center: [0.56, 0.06], radius: 0.04}
  S5: {center: [0.56, 0.16], radius: 0.04}
  S6: {center: [0.56, 0.26], radius: 0.04}
camera: {eye: [1.10, 0.0, 0.80], target: [0.50, 0.0, 0.02], up: [0, 0, 1], fov: 50,
         width: 320, height: 240, near: 0.05, far: 3.0, fps: 30}
robot: {urdf: franka_panda/panda.urdf, base: [0, 0, 0]}
goal:
  red:     {at: G1, in: tray}
  yellow:  {at: G2, in: tray}
  green:   {at: G3, in: tray}
  blue:    {at: G4, in: tray}
  cyan:    {at: G1, on: [red], in: tray}
  magenta: {at: G2, on: [yellow], in: tray}
