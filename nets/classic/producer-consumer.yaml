# A producer and a consumer sharing a bounded buffer of capacity 3.
petrictl: 1
name: producer-consumer
description: >-
  A producer makes items and puts them into a buffer with three slots; a consumer takes
  them out and uses them. The free and full slots always add up to 3 (a place invariant),
  so the buffer is 3-bounded; the net is live and reversible.
places:
  producing: {name: producer making an item}
  ready: {name: producer holds an item}
  free: {name: free buffer slots}
  full: {name: full buffer slots}
  waiting: {name: consumer waiting for an item}
  consuming: {name: consumer using an item}
transitions:
  produce: {name: make an item, in: [producing], out: [ready]}
  put: {name: put the item into the buffer, in: [ready, free], out: [producing, full]}
  take: {name: take an item from the buffer, in: [full, waiting], out: [free, consuming]}
  consume: {name: use the item, in: [consuming], out: [waiting]}
markings:
  initial: {producing: 1, free: 3, waiting: 1}
  buffer_full: {producing: 1, full: 3, waiting: 1}
