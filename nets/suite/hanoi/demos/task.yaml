# The seven moves of the three-block tower from A to C, smallest first: the rule (one
# block at a time, never a larger one on a smaller one) is shown, not written.
moves:
  - {object: small,  to: C}
  - {object: medium, to: B}
  - {object: small,  to: B, on: [medium]}
  - {object: large,  to: C}
  - {object: small,  to: A}
  - {object: medium, to: C, on: [large]}
  - {object: small,  to: C, on: [medium]}
