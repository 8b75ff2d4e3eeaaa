"""Robot models: serial chains from DH tables, joint placements (URDF) and presets."""

from __future__ import annotations

from trajik.models.chain import Chain, Joint
from trajik.models.dh import dh_chain
from trajik.models.limits import JointLimits, LimitViolation, LinearLimit
from trajik.models.urdf import chain_from_urdf

__all__ = ["Chain", "Joint", "JointLimits", "LimitViolation", "LinearLimit",
           "chain_from_urdf", "dh_chain"]
