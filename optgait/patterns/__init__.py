"""Closed-form gait patterns: references and warm starts for the NLP."""
