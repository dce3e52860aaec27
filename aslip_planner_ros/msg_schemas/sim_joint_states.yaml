name: sim/joint_states
kind: topic
type: sensor_msgs/msg/JointState
node: aslip_simulator
direction: publishes
qos: {reliability: reliable, durability: volatile, depth: 100}
meaning: The leg during the simulated step.
fields:
  name: {meaning: "[leg_setpoint]", units: "-"}
  position[0]: {meaning: set-point length r0, units: m}
  effort[0]: {meaning: axial leg force (zero in flight), units: N}
