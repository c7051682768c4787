"""The guidance modes: the branches of the 2D path selection's flowchart (Fig. 3).

One ``Mode`` per outcome of a guidance cycle. A ``StrEnum``: each member *is* its string
value, so the log's ``mode`` column, the event kinds and the summary's ``counts`` and
``mode_time_s`` keys read as before ("direct", "turn_left", ...), and a mode compares equal to
the string a log or a summary file gives back. This module imports nothing of the package, so
every layer (guidance, the gym law, the loop's judge, the battery, the pictures) can use it.
"""

from __future__ import annotations

from enum import StrEnum


class Mode(StrEnum):
    """What the guidance flies this cycle (Fig. 3, top to bottom; docs/guidance.md)."""

    # "The guidance begins by checking for a clear path directly to the reference point."
    DIRECT = "direct"
    # A clear path to a turning point left (right) of the reference point bearing.
    TURN_LEFT = "turn_left"
    TURN_RIGHT = "turn_right"
    # Neither: "the guidance commands a hover-and-turn maneuver toward the reference point
    # bearing".
    HOVER_TURN = "hover_turn"
    # Still no clear path when pointing at the reference point: straight to it, the altitude
    # profile (Fig. 4) climbing over what is in the way (contour flight).
    CONTOUR = "contour"


# The two lateral-path modes (Fig. 3: "that path is selected").
TURN_MODES = (Mode.TURN_LEFT, Mode.TURN_RIGHT)
