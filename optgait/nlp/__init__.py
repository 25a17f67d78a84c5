"""The gait NLP: variable layout, constraint families, objective, building and solving."""

from optgait.nlp.build import Nlp, build_nlp
from optgait.nlp.solve import SolverResult, solve

__all__ = ["Nlp", "SolverResult", "build_nlp", "solve"]
