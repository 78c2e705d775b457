# An unbounded net: parts arrive from outside and nothing limits the arrivals.
petrictl: 1
name: generator
description: >-
  An open queue. 'arrive' has no input place, so it is always enabled and the queue place
  is unbounded; 'restock' is a loop that puts back the token it takes and adds one more to
  the stock, so stock is unbounded too. A coverability analysis (Karp-Miller) names both
  places with omega.
places:
  queue: {name: parts waiting}
  server: {name: server idle}
  busy: {name: server working on a part}
  supplier: {name: supplier ready}
  stock: {name: spare parts in stock}
transitions:
  arrive: {name: a part arrives, in: [], out: [queue]}
  start: {name: start serving a part, in: [queue, server], out: [busy]}
  finish: {name: finish serving, in: [busy], out: [server]}
  restock: {name: supplier adds a spare part, in: [supplier], out: [supplier, stock]}
markings:
  initial: [server, supplier]
