# The task as the person first shows it: red to CR, blue to CL beside it, green on top of both.
moves:
  - {object: red, to: CR}
  - {object: blue, to: CL}
  - {object: green, to: C, on: [blue, red]}
