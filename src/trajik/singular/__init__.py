"""Singularities: detection and admissibility along a reference, the IRb-6 normal form, passage.

* :mod:`trajik.singular.irb6` — the explicit normal-form solution of Muszyński & Tchoń;
* :mod:`trajik.singular.inversion` — the paper's inversion algorithm (steps 1–7), glued;
* :mod:`trajik.singular.analysis` — crossings, their type and admissibility (:func:`analyze`);
* :mod:`trajik.singular.passage` — the generic passage planned around a run
  (``trajik.track(..., passage=True)``; its settings :class:`PassageSettings`);
* :mod:`trajik.singular.generated` — references with a known joint answer, for testing passages.
"""

from __future__ import annotations

from trajik.singular.analysis import Crossing, SingularityReport, analyze
from trajik.singular.generated import JointPathReference, polynomial_path
from trajik.singular.inversion import Inversion, invert_irb6, normal_form_trajectory
from trajik.singular.passage import PassageSettings

__all__ = ["Crossing", "Inversion", "JointPathReference", "PassageSettings",
           "SingularityReport", "analyze", "invert_irb6", "normal_form_trajectory",
           "polynomial_path"]
