# An unknown error inside the swap: just after swap.t1 (red to SM) the person pushes red off
# SM, onto the table beside it, a state no net knows. Teach the correction with
# --teach nets/hier12/demos/fix-red.yaml; the lesson is kept in sub/swap.yaml.
perturbations:
  - {when: after, action: swap.t1, move: {object: red, to: SM, offset: [0.0, 0.12]}}
