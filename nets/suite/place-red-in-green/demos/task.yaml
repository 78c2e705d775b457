# The red block into the green bowl; the distractors are left where they are (one red
# block and one green bowl: one move, so no second order).
moves:
  - {object: red, to: G, in: green}
