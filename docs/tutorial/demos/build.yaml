# The person shows the task: blue to the centre, then yellow on top of it.
moves:
  - {object: blue, to: C}
  - {object: yellow, to: C, on: [blue]}
