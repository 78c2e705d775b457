# A cyclic robot work cell: a robot feeds a machine and unloads it into an output buffer.
petrictl: 1
name: workcell
description: >-
  Two raw parts circulate through a work cell. The robot picks a raw part only when the
  machine is free (picking reserves the machine), loads it, the machine processes it, the
  robot unloads the finished part into an output buffer of two slots, and shipping a part
  brings a new raw part in. Robot, machine, buffer slots and parts are each conserved, so
  the net is bounded; it is live and reversible (the initial marking is a home marking).
places:
  raw: {name: raw parts waiting}
  robot_idle: {name: robot idle}
  robot_raw: {name: robot holds a raw part}
  robot_done: {name: robot holds a finished part}
  machine_idle: {name: machine idle}
  machine_busy: {name: machine processing}
  machine_done: {name: machine holds a finished part}
  slot_free: {name: free output slots}
  slot_full: {name: finished parts in the output buffer}
transitions:
  pick: {name: robot picks a raw part, in: [raw, robot_idle, machine_idle], out: [robot_raw]}
  load: {name: robot loads the machine, in: [robot_raw], out: [robot_idle, machine_busy]}
  process: {name: machine processes the part, in: [machine_busy], out: [machine_done]}
  unload: {name: robot unloads the machine, in: [machine_done, robot_idle],
           out: [robot_done, machine_idle]}
  place: {name: robot puts the part into the buffer, in: [robot_done, slot_free],
          out: [robot_idle, slot_full]}
  ship: {name: ship a part; a new raw part arrives, in: [slot_full], out: [slot_free, raw]}
markings:
  initial: {raw: 2, robot_idle: 1, machine_idle: 1, slot_free: 2}
