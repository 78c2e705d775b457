# A two-block tower: yellow starts at the left, blue at the right; the goal is blue at the
# centre with yellow on top of it.
petrictl_scene: 1
name: tower
seed: 3
objects:
  yellow: {colour: yellow, size: [0.05, 0.05, 0.05], mass: 0.10, start: {at: L}}
  blue:   {colour: blue,   size: [0.05, 0.05, 0.05], mass: 0.10, start: {at: R}}
regions:
  L: {center: [0.50,  0.25], radius: 0.08}
  C: {center: [0.50,  0.00], radius: 0.05}
  R: {center: [0.50, -0.25], radius: 0.08}
camera: {eye: [1.10, 0.0, 0.80], target: [0.50, 0.0, 0.02], up: [0, 0, 1], fov: 50,
         width: 320, height: 240, near: 0.05, far: 3.0, fps: 30}
goal:
  blue:   {at: C}
  yellow: {at: C, on: [blue]}
