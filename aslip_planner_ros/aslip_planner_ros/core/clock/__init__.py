"""The robot's clock: when the next touchdown comes (timing), what a plan
predicts for the next apex (prediction), and a plan taking over from the one
in force mid-step (handover)."""
