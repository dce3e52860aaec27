"""The robot's clock: when the next touchdown comes (timing), what a plan
predicts for the next apex (prediction), a plan taking over from the one in
force mid-step (handover), and which plan answers a request, with the steps
solved ahead of it (answer_policy)."""
