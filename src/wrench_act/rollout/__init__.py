"""Running a trained policy on a robot: inference scheduling and the 50 Hz rollout loop."""
