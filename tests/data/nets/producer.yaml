# Test net: an unbounded producer; every `produce` adds a token to `buffer`.
petrictl: 1
name: producer
places:
  ready: {tokens: 1}
  buffer: {}
  done: {}
transitions:
  produce: {in: [ready], out: [ready, buffer]}
  finish: {in: [ready], out: [done]}
markings:
  goal: [done]
