# The task as the person shows it: red to CR and green on it, then blue to CL and yellow on it.
moves:
  - {object: red, to: CR}
  - {object: green, to: CR, on: [red]}
  - {object: blue, to: CL}
  - {object: yellow, to: CL, on: [blue]}
