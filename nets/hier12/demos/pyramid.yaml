# The pyramid alone: lime and teal to the centre, the brown bar on both, navy on the bar.
moves:
  - {object: lime, to: PCL}
  - {object: teal, to: PCR}
  - {object: brown, to: PC, on: [lime, teal]}
  - {object: navy, to: PC, on: [brown]}
