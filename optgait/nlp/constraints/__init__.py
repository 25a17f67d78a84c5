"""Constraint families, one module each, sharing :mod:`optgait.nlp.constraints.base`."""
