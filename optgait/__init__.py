"""optgait: trajectory optimisation of biped and lower-limb-exoskeleton gaits.

The flow of data is ``load_problem`` → ``build_nlp`` → ``solve`` → ``check``; see
``docs/architecture.md``.
"""

__version__ = "0.1.0"
