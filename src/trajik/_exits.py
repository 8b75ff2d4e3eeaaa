"""The exit codes of trajik's commands, and of the processes they fork: one table.

``trajik run``, ``trajik batch`` and ``trajik demo`` end with one of them (a batch: the worst of
its runs'); a forked writer's task reports :data:`EXIT_INTERRUPTED` when Ctrl-C stopped it.
"""

from __future__ import annotations

__all__ = ["EXIT_BAD_INPUT", "EXIT_EVENTS", "EXIT_INTERRUPTED", "EXIT_NOT_FINISHED", "EXIT_OK"]

#: Solved cleanly.
EXIT_OK = 0
#: Solved, with events to look at (limits, an inexact passage, divergence).
EXIT_EVENTS = 1
#: Bad input: one line naming the field and the fix, no traceback without ``--debug``.
EXIT_BAD_INPUT = 2
#: A run the batch could not finish for a reason outside its input: its worker process died
#: (killed, out of memory) or it never reached one. ``--resume`` runs it again.
EXIT_NOT_FINISHED = 3
#: Stopped by Ctrl-C or a kill: the shell's code for it (128 + SIGINT).
EXIT_INTERRUPTED = 130
