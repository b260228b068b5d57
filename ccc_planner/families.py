"""The path families both copies enumerate: the Dubins words (paper Section 2) and the four CCC families of the
paper's strategies with their straight-line limits (Sections 4 and 6).

Constants shared by the vectorised code (:mod:`.dubins`, :mod:`.ccc`, :mod:`.search`) and its float twin
(:mod:`.fast`), which live in neither.
"""

from __future__ import annotations

import math

#: The six Dubins words, in the order used for tie-breaking and word indices.
WORDS: tuple[str, ...] = ("LSL", "RSR", "LSR", "RSL", "LRL", "RLR")
#: Candidate names (both CCC solutions of each word), the order of every candidate index.
CANDIDATE_NAMES: tuple[str, ...] = ("LSL", "RSR", "LSR", "RSL", "LRL_short", "LRL_long", "RLR_short", "RLR_long")
#: Turn sign of a word's letter: +1 left, -1 right.
TURN_SIGN = {"L": 1.0, "R": -1.0}

#: pi / 2 (radians): k = +-pi/2 is a straight middle (Corollary on straight lines).
HALF_PI = 0.5 * math.pi
#: Terminal-radius signs (r1, r3) of the four families of the paper's strategies (both searches' order).
SIGN_PAIRS = ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0))
#: The straight-line limits k (radians) in [-pi/2, 3pi/2], in the order ties go to (the first).
POLES = (-HALF_PI, HALF_PI, 1.5 * math.pi)

__all__ = ["CANDIDATE_NAMES", "HALF_PI", "POLES", "SIGN_PAIRS", "TURN_SIGN", "WORDS"]
