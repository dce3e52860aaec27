name: /clock
kind: topic
type: rosgraph_msgs/msg/Clock
node: aslip_simulator
direction: publishes
qos: {reliability: reliable, durability: volatile, depth: 100}
meaning: Simulated time (nodes may use it with use_sim_time).
fields:
  clock: {meaning: simulated time, units: s}
