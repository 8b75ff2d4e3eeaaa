"""CLIK schemes (laws, generalised inverses, gains) and position-level IK."""

from __future__ import annotations

from trajik.schemes.ik import IKSolution, solve_ik
from trajik.schemes.laws import LAWS, Law
from trajik.schemes.scheme import INVERSES, Scheme

__all__ = ["INVERSES", "LAWS", "IKSolution", "Law", "Scheme", "solve_ik"]
