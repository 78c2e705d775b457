# Dijkstra's dining philosophers, five of them, each taking the left fork first.
# Classic deadlock: every philosopher holds the left fork and waits for the right one.
petrictl: 1
name: philosophers
description: >-
  Five dining philosophers around a table with five forks. A philosopher takes the left
  fork, then the right one, eats, and puts both back. The net deadlocks when all five hold
  their left fork (think_i -> left_i for every i): no transition is enabled.
places:
  think1: {name: philosopher 1 thinking}
  left1: {name: philosopher 1 holds the left fork}
  eat1: {name: philosopher 1 eating}
  think2: {name: philosopher 2 thinking}
  left2: {name: philosopher 2 holds the left fork}
  eat2: {name: philosopher 2 eating}
  think3: {name: philosopher 3 thinking}
  left3: {name: philosopher 3 holds the left fork}
  eat3: {name: philosopher 3 eating}
  think4: {name: philosopher 4 thinking}
  left4: {name: philosopher 4 holds the left fork}
  eat4: {name: philosopher 4 eating}
  think5: {name: philosopher 5 thinking}
  left5: {name: philosopher 5 holds the left fork}
  eat5: {name: philosopher 5 eating}
  fork1: {name: fork 1 on the table}
  fork2: {name: fork 2 on the table}
  fork3: {name: fork 3 on the table}
  fork4: {name: fork 4 on the table}
  fork5: {name: fork 5 on the table}
transitions:
  take_left1: {name: philosopher 1 takes fork 1, in: [think1, fork1], out: [left1]}
  take_right1: {name: philosopher 1 takes fork 2, in: [left1, fork2], out: [eat1]}
  release1: {name: philosopher 1 puts both forks back, in: [eat1], out: [think1, fork1, fork2]}
  take_left2: {name: philosopher 2 takes fork 2, in: [think2, fork2], out: [left2]}
  take_right2: {name: philosopher 2 takes fork 3, in: [left2, fork3], out: [eat2]}
  release2: {name: philosopher 2 puts both forks back, in: [eat2], out: [think2, fork2, fork3]}
  take_left3: {name: philosopher 3 takes fork 3, in: [think3, fork3], out: [left3]}
  take_right3: {name: philosopher 3 takes fork 4, in: [left3, fork4], out: [eat3]}
  release3: {name: philosopher 3 puts both forks back, in: [eat3], out: [think3, fork3, fork4]}
  take_left4: {name: philosopher 4 takes fork 4, in: [think4, fork4], out: [left4]}
  take_right4: {name: philosopher 4 takes fork 5, in: [left4, fork5], out: [eat4]}
  release4: {name: philosopher 4 puts both forks back, in: [eat4], out: [think4, fork4, fork5]}
  take_left5: {name: philosopher 5 takes fork 5, in: [think5, fork5], out: [left5]}
  take_right5: {name: philosopher 5 takes fork 1, in: [left5, fork1], out: [eat5]}
  release5: {name: philosopher 5 puts both forks back, in: [eat5], out: [think5, fork5, fork1]}
markings:
  initial: [think1, think2, think3, think4, think5, fork1, fork2, fork3, fork4, fork5]
  deadlock: [left1, left2, left3, left4, left5]
