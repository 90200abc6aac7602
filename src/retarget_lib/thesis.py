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

TABLE_6_COLUMNS: tuple[str, ...] = (
    "Min/max each value",
    "Min/max each xyz",
    "Random 100",
    "Random 200",
    "Random 300",
)
"""The training-set selections compared in Table 6, with the thesis's column titles."""

TABLE_6: dict[str, tuple[float, ...]] = {
    "angry": (1075853.125, 1158106.016, 1093600.197, 1078826.853, 1076569.469),
    "frustrated": (614017.7993, 638925.8708, 597899.0464, 592974.666, 592989.3142),
    "happy": (724800.8891, 781465.8081, 766586.2642, 746980.7439, 743279.3276),
    "neutral": (566441.1547, 627773.0563, 565947.0097, 560307.1253, 562446.5585),
    "sad": (433012.3712, 508619.5069, 409199.9949, 404973.4897, 406622.3582),
    "total": (3414125.339, 3714890.258, 3433232.512, 3384062.878, 3381907.027),
}
"""Table 6 (appendix B): the RBFN's total cost on each expression's test sequence, per selection."""

TABLE_17_S: dict[str, tuple[float, float]] = {
    "RBFN": (3.717, 6 * 60 + 31.997),
    "RNN": (19 * 3600 + 37 * 60 + 59.991, 36.605),
}
"""Table 17 (appendix B): (training, testing) time in seconds of each method, on the 5 test sequences."""
