"""Whole-body verification: Pinocchio models, whole-body IK, inverse dynamics and contact forces."""
