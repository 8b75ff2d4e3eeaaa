"""The keys a scenario's ``[scheme]``, ``[run]`` and ``[output]`` tables take, and their choices.

A table of names only, so that what needs the vocabulary (the command line's options, the
documentation's tests) does not load the solver with :mod:`trajik.scenarios.settings`, which
builds the objects.
"""

from __future__ import annotations

__all__ = ["DEFAULT_FIGURES", "DEFAULT_FORMATS", "FIGURES", "FORMATS", "METHODS",
           "OBJECTIVE_KEYS", "OUTPUT_KEYS", "PASSAGE_KEYS", "RETIME_KEYS", "RUN_KEYS",
           "SCHEME_KEYS"]

SCHEME_KEYS = ("law", "inverse", "K", "Kp", "Kd", "Kv", "damping", "threshold", "null_gain",
               "q_rest", "degrees", "objectives", "null_damping", "weights", "enforce_limits",
               "primary_rows")
#: ``type`` of an entry of ``scheme.objectives``, and the keys it takes besides ``type``.
OBJECTIVE_KEYS = {"posture": ("gain", "q_rest", "degrees"),
                  "joint-limit-avoidance": ("gain", "zone"), "manipulability": ("gain",)}
RUN_KEYS = ("dt", "integrator", "t_start", "t_end", "q0", "q_guess", "qd0", "degrees",
            "method", "start_tolerance", "allow_start_error", "error_tolerance", "passage_window",
            "admissibility_tolerance", "fallback_speed", "passage_remedy")
#: Keys of the generic singular passage (``method = "generic"``).
PASSAGE_KEYS = ("passage_window", "admissibility_tolerance", "fallback_speed", "passage_remedy")
OUTPUT_KEYS = ("directory", "formats", "figures", "report", "degrees")
METHODS = ("clik", "normal-form", "generic")
FORMATS = ("csv", "npz", "json", "ros2")
#: Formats written when ``output.formats`` is not given.
DEFAULT_FORMATS = ("csv", "npz", "json")
RETIME_KEYS = ("velocity", "acceleration", "dt")
#: Figures a run can draw: :mod:`trajik.results.plots` (errors, joints, sigma, limits) and
#: :func:`trajik.results.postures.plot_postures`.
FIGURES = ("errors", "joints", "sigma", "postures", "limits")
#: Figures drawn when ``output.figures`` is not given.
DEFAULT_FIGURES = ("errors", "joints", "sigma")
