"""Variants of the bundled problems shared by several test modules (data only)."""

from __future__ import annotations

from typing import Any

INFEASIBLE_VARIANTS: list[tuple[str, dict[str, Any]]] = [
    # A normal force per foot above the weight share (or the weight) cannot be met in single
    # or double support (Ipopt, without the swing-reach rows and its infeasibility
    # heuristics, proved it in 20-90 iterations on 2026-12-21).
    ("seed001_human_like", {"constraints.friction.min_normal_force": 600}),
    ("seed001_human_like_sec4", {"constraints.friction.min_normal_force": 500}),
    ("seed001_human_like_sec4", {"constraints.friction.min_normal_force": 300}),
    ("seed000_wap2_exo", {"constraints.friction.min_normal_force": 1000}),
    # The seed 002 walk on a 100 ms grid in any case (at 50 ms Ipopt takes 7 s or more).
    ("seed002_biped14_walk", {"constraints.friction.min_normal_force": 600,
                              "discretisation.dt": 0.1}),
    # Friction usage held below 0.01 (mu 0.7, margin 0.69): Ipopt names friction alone.
    ("seed001_human_like", {"constraints.friction.margin": 0.69}),
    # An 8 cm margin inside the stability annulus: Ipopt names the stability circle.
    ("seed001_human_like", {"constraints.stability_circle.margin": 0.08}),
]
"""Infeasible on the 100 ms grid (:data:`INFEASIBLE_DT`, unless the variant sets its own) as
on the 50 ms grid: both backends say so, the family the override targets named.

Both backends also said infeasible on seed 000 with 1500 N, seed 002 with 500 and 900 N,
seed 001 with 300 N (2026-12-21, before the swing-reach rows were on by default).
"""

INFEASIBLE_DT = 0.1
"""The grid the infeasible variants are solved on unless they set their own [s]: each is
infeasible on it as on the 50 ms grid, and Ipopt proves it 2-4 times sooner."""


def cause(overrides: dict[str, Any]) -> str:
    """The constraint family a variant's override makes infeasible (``constraints.NAME.*``)."""
    return next(key.split(".")[1] for key in overrides if key.startswith("constraints."))
