"""CLIK schemes (laws, generalised inverses, gains) and position-level IK."""

from __future__ import annotations

from trajik.schemes.ik import IKSolution, solve_ik
from trajik.schemes.scheme import INVERSES, LAWS, PackedScheme, Scheme

__all__ = ["INVERSES", "LAWS", "IKSolution", "PackedScheme", "Scheme", "solve_ik"]
