# VI-A: the run starts in mu2 (red already at CR). The robot plans t2 t3.
perturbations:
  - {when: before, move: [{object: red, to: CR}]}
