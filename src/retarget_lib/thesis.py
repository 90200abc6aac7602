"""Facts and numbers from the thesis that the book compares against.

Everything here is quoted from van Oosterom (2018) with the section or table it
comes from; nothing here is a measurement. Chapters print these beside what
the code measures, in columns marked "thesis".
"""

from __future__ import annotations

FPS = 120
"""IEMOCAP's motion-capture frame rate (section 4)."""

N_FACE_MARKERS = 53
"""Face markers used as input: 53 x 3 = 159 values a frame (section 5.3.3)."""

MAX_STEP_MM = 0.5
"""The jump rule's largest normal change of a coordinate in one frame (section 4.1)."""

ZERO_WEIGHT_SHARE = 0.39
"""Share of the RNN training targets whose blendshape weight is 0 (section 5.3.1)."""

TEST_SEQUENCE_S = 20
"""Length of each expression's held-out test sequence, in seconds (Appendix A, section 6.2)."""

RBFN_FRAMES_PER_EXPRESSION = 20
"""RBFN training frames drawn at random per expression (Appendix A)."""

RNN_WINDOWS_PER_EXPRESSION = 20_000
"""RNN training windows of 11 frames per expression (Appendix A)."""

SESSION_USED = "Session 1, female actor"
"""The recording the thesis trains and tests on (section 4)."""
