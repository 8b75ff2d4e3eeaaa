"""What trajik prints for a terminal: lines of at most :data:`WIDTH` columns (:func:`fill`)."""

from __future__ import annotations

import textwrap

__all__ = ["WIDTH", "fill"]

#: The widest line a command prints: it reads in an 80-100 column terminal.
WIDTH = 100


def fill(text: str, indent: str = "", continuation: str = "    ") -> str:
    """``text`` wrapped at :data:`WIDTH` columns, between words only.

    The first line starts with ``indent``, the others with ``continuation``; a word longer than
    a line (a path) is kept whole.

    >>> lines = fill("word " * 40, indent="  ").splitlines()
    >>> [len(line) for line in lines], lines[1][:9]
    ([96, 98, 13], '    word ')
    """
    return textwrap.fill(text, WIDTH, initial_indent=indent, subsequent_indent=continuation,
                         break_on_hyphens=False, break_long_words=False)
