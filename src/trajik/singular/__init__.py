"""Singularities: detection and admissibility along a reference, the IRb-6 normal form, passage.

* :mod:`trajik.singular.irb6` — the explicit normal-form solution of Muszyński & Tchoń;
* :mod:`trajik.singular.generated` — references with a known joint answer, for testing passages;
* the generic passage itself runs inside :func:`trajik.track` (``passage=True``).
"""

from __future__ import annotations

from trajik.singular.generated import JointPathReference, polynomial_path

__all__ = ["JointPathReference", "polynomial_path"]
