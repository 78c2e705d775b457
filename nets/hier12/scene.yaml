# Twelve blocks in three groups side by side (issue 28's example of a hierarchical task):
# a swap on the robot's left (S), a tower in the middle (T), a pyramid on its right (P).
# Robot at the origin looking along +x: its left is +y; N is near the robot, F far from it.
petrictl_scene: 1
name: hier12
description: >-
  Swap: red (on orange at SN) and yellow (on blue at SF) change stacks. Tower: purple, cyan,
  magenta and grey stacked at TC. Pyramid: lime and teal side by side, the brown bar on
  both, navy on the bar.
seed: 28
table_height: 0.0
time_step: 0.008333333333333333
objects:
  orange:  {colour: orange,  size: [0.05, 0.05, 0.05], mass: 0.10, start: {at: SN}}
  red:     {colour: red,     size: [0.05, 0.05, 0.04], mass: 0.10, start: {at: SN, on: [orange]}}
  blue:    {colour: blue,    size: [0.05, 0.05, 0.05], mass: 0.10, start: {at: SF}}
  yellow:  {colour: yellow,  size: [0.05, 0.05, 0.04], mass: 0.10, start: {at: SF, on: [blue]}}
  purple:  {colour: purple,  size: [0.05, 0.05, 0.05], mass: 0.10, start: {at: TX}}
  cyan:    {colour: cyan,    size: [0.05, 0.05, 0.04], mass: 0.10, start: {at: TN}}
  magenta: {colour: magenta, size: [0.05, 0.05, 0.04], mass: 0.10, start: {at: TF}}
  grey:    {colour: "#808080", size: [0.05, 0.05, 0.04], mass: 0.10, start: {at: TY}}
  lime:    {colour: "#8fd400", size: [0.05, 0.05, 0.05], mass: 0.10, start: {at: PN}}
  teal:    {colour: "#008080", size: [0.05, 0.05, 0.05], mass: 0.10, start: {at: PF}}
  brown:   {colour: "#8b4513", size: [0.05, 0.16, 0.04], mass: 0.12, start: {at: PX}}
  navy:    {colour: "#000080", size: [0.05, 0.05, 0.04], mass: 0.10, start: {at: PY}}
regions:
  SN:  {center: [0.38,  0.30], radius: 0.04}
  SM:  {center: [0.50,  0.30], radius: 0.04}
  SF:  {center: [0.62,  0.30], radius: 0.04}
  TX:  {center: [0.50,  0.13], radius: 0.03}
  TN:  {center: [0.38,  0.00], radius: 0.04}
  TC:  {center: [0.50,  0.00], radius: 0.03}
  TF:  {center: [0.62,  0.00], radius: 0.04}
  TY:  {center: [0.64,  0.13], radius: 0.03}
  PN:  {center: [0.38, -0.30], radius: 0.04}
  PCL: {center: [0.50, -0.24], radius: 0.03}
  PC:  {center: [0.50, -0.30], radius: 0.03}
  PCR: {center: [0.50, -0.36], radius: 0.03}
  PF:  {center: [0.64, -0.30], radius: 0.04}
  PX:  {center: [0.64, -0.14], radius: 0.04}
  PY:  {center: [0.38, -0.14], radius: 0.03}
camera: {eye: [1.20, 0.0, 1.00], target: [0.50, 0.0, 0.02], up: [0, 0, 1], fov: 60,
         width: 320, height: 240, near: 0.05, far: 3.0, fps: 30}
robot: {urdf: franka_panda/panda.urdf, base: [0, 0, 0]}
goal:
  orange:  {at: SN}
  yellow:  {at: SN, on: [orange]}
  blue:    {at: SF}
  red:     {at: SF, on: [blue]}
  purple:  {at: TC}
  cyan:    {at: TC, on: [purple]}
  magenta: {at: TC, on: [cyan]}
  grey:    {at: TC, on: [magenta]}
  lime:    {at: PCL}
  teal:    {at: PCR}
  brown:   {at: PC, on: [lime, teal]}
  navy:    {at: PC, on: [brown]}
