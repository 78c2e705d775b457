# A known error inside the tower: just after tower.t2 (cyan on purple) the person puts cyan
# back at TN, a state the tower's net knows. The robot replans inside the tower and goes on.
perturbations:
  - {when: after, action: tower.t2, move: {object: cyan, to: TN}}
