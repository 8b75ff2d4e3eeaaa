"""The table of CLIK laws: every fact about a law in one place.

The scheme (:class:`~trajik.schemes.Scheme`), the run (:mod:`trajik.integration`), the
singular passage (:mod:`trajik.singular.passage`), the scenario layer and the documentation all
read :data:`LAWS`; the compiled loop reads the law's ``code`` in one branch of
:func:`trajik._kernels.laws.law_rhs`. Adding a law is one entry here and one branch there
(``ARCHITECTURE.md`` walks through it).

Equation numbers are those of the CLIK paper (see ``docs/theory.md`` §2).

Examples
--------
>>> LAWS["resolved-acceleration"].equation
'(11) qdd = J^# (xdd_d - Jdot qd + Kd edot + Kp e)'
>>> law_named("eq5").name, law_named("eq5").order
('transpose', 1)
"""

from __future__ import annotations

from dataclasses import dataclass

from trajik._kernels import laws as _k
from trajik.exceptions import InvalidScheme

__all__ = ["LAWS", "Law", "law_named"]


@dataclass(frozen=True)
class Law:
    """One CLIK law.

    Attributes
    ----------
    name : str
        The law's name (``Scheme(law=...)``, ``scheme.law`` in a scenario).
    code : int
        Its branch in the compiled loop (:mod:`trajik._kernels.laws`).
    equation : str
        The law as text, with the paper's equation number.
    order : {1, 2}
        1: the law commands joint velocities; 2: joint accelerations.
    gains : tuple of str
        The :class:`~trajik.schemes.Scheme` gains it reads (``K``; ``Kp``, ``Kd``; ``Kv``).
    inverts : bool
        It applies a generalised inverse ``J^#`` (False: the transpose ``J^T``, which needs no
        square or full-rank Jacobian).
    passage : bool
        The generic singular passage (``track(..., passage=True)``) supports it.
    aliases : tuple of str
        Other names accepted for it.
    summary : str
        One line for listings.
    """

    name: str
    code: int
    equation: str
    order: int
    gains: tuple[str, ...]
    inverts: bool
    passage: bool
    aliases: tuple[str, ...] = ()
    summary: str = ""

    @property
    def is_second_order(self) -> bool:
        """True when the law outputs joint accelerations."""
        return self.order == 2


LAWS: dict[str, Law] = {law.name: law for law in (
    Law("resolved-rate", _k.RESOLVED_RATE, "qd = J^# xd_d (open loop)", 1, (), True, True,
        summary="open-loop resolved rate: no error feedback"),
    Law("inverse", _k.FIRST_INVERSE, "(6) qd = J^# (xd_d + K e)", 1, ("K",), True, True,
        ("eq6", "clik1"), "first order, Jacobian inverse"),
    Law("transpose", _k.FIRST_TRANSPOSE, "(5) qd = J^T K e", 1, ("K",), False, False,
        ("eq5",), "first order, Jacobian transpose"),
    Law("second-order", _k.SECOND_NO_FF, "(9) qdd = J^# (-Jdot qd + Kp e - Kd J qd)", 2,
        ("Kp", "Kd"), True, False, ("eq9",), "second order, no feed-forward"),
    Law("second-order-transpose", _k.SECOND_TRANSPOSE,
        "(10) qdd = J^T (Kp e + Kd edot) - Kv qd", 2, ("Kp", "Kd", "Kv"), False, False,
        ("eq10",), "second order, Jacobian transpose with joint damping"),
    Law("resolved-acceleration", _k.SECOND_INVERSE,
        "(11) qdd = J^# (xdd_d - Jdot qd + Kd edot + Kp e)", 2, ("Kp", "Kd"), True, True,
        ("eq11", "clik2"), "second order, resolved acceleration (the paper's scheme)"),
)}

_BY_ALIAS: dict[str, Law] = {a: law for law in LAWS.values() for a in (law.name, *law.aliases)}


def law_named(name: object, field: str = "law") -> Law:
    """The law called ``name`` (or one of its aliases).

    Raises
    ------
    InvalidScheme
        Naming ``field`` and listing the laws when ``name`` is none of them.
    """
    law = _BY_ALIAS.get(name) if isinstance(name, str) else None
    if law is None:
        raise InvalidScheme(field, "unknown law", got=name,
                            expected="one of " + ", ".join(_BY_ALIAS))
    return law
