# Test net: three dining philosophers; each takes the left fork, then the right one, eats
# and puts both back. All take their left fork and the net deadlocks.
petrictl: 1
name: philosophers3
places:
  think0: {tokens: 1}
  think1: {tokens: 1}
  think2: {tokens: 1}
  fork0: {tokens: 1}
  fork1: {tokens: 1}
  fork2: {tokens: 1}
  left0: {}
  left1: {}
  left2: {}
  eat0: {}
  eat1: {}
  eat2: {}
transitions:
  take_left0: {in: [think0, fork0], out: [left0]}
  take_right0: {in: [left0, fork1], out: [eat0]}
  release0: {in: [eat0], out: [think0, fork0, fork1]}
  take_left1: {in: [think1, fork1], out: [left1]}
  take_right1: {in: [left1, fork2], out: [eat1]}
  release1: {in: [eat1], out: [think1, fork1, fork2]}
  take_left2: {in: [think2, fork2], out: [left2]}
  take_right2: {in: [left2, fork0], out: [eat2]}
  release2: {in: [eat2], out: [think2, fork2, fork0]}
markings:
  goal: [eat0]
