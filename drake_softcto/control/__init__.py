"""Feedback control around the planner (receding-horizon MPC)."""
