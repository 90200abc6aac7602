"""Facts and numbers from the thesis that the book compares against.

Everything here is quoted from van Oosterom (2018) with the section or table it
comes from; nothing here is a measurement. Chapters print these beside what
the code measures, in columns marked "thesis".
"""

from __future__ import annotations

from typing import Any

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

TABLE_3: dict[str, dict[str, tuple[float, ...]]] = {
    "RBFN": {
        "eyes": (77673.33863, 51652.93689, 69361.02799, 29421.32481, 70910.79507),
        "brows": (170830.4391, 76997.38767, 69607.44765, 33422.32102, 48029.61052),
        "mouth": (452220.7416, 223114.6833, 389144.2244, 315032.8154, 99563.35595),
        "total": (1093599.338, 597898.5932, 766585.6658, 565946.5197, 409199.4966),
    },
    "RNN": {
        "eyes": (102449.1128, 58550.80988, 72916.66126, 35702.55761, 73517.10054),
        "brows": (171840.3323, 78221.13787, 80079.22977, 35572.32923, 38656.77095),
        "mouth": (627923.4478, 319158.947, 506471.5337, 486950.6468, 190990.3878),
        "total": (1340017.353, 744407.1802, 918582.3056, 761780.5744, 492076.3114),
    },
}
"""Table 3 (section 6.1): test cost per method, region and expression (angry, frustrated,
happy, neutral, sad); the thesis says the sequences' first and last frames were skipped
for both methods."""

SECTION_6_1_RANGES: dict[str, tuple[tuple[str, float], tuple[str, float]]] = {
    "eyes": (("sad", 3.7), ("angry", 31.6)),
    "brows": (("sad", -19.4), ("happy", 15.0)),
    "mouth": (("happy", 29.8), ("sad", 91.6)),
    "total": (("happy", 19.6), ("neutral", 34.6)),
}
"""Section 6.1's quoted ranges: per region, (expression, % more cost of the RNN than the RBFN)
at the low and the high end; a negative value is the thesis's "less cost"."""

TABLE_4: dict[str, tuple[float, float, int, float, str]] = {
    "angry": (3.182795699, 1.327510699, 93, -5.936549425, "RBFN significantly better"),
    "frustrated": (2.903225806, 1.218711784, 93, -8.67876017, "RBFN significantly better"),
    "happy": (3.548387097, 1.517144817, 93, -2.870653526, "RBFN significantly better"),
    "neutral": (3.836956522, 1.40090944, 92, -1.116316345, "No significance"),
    "sad": (3.860215054, 1.083516754, 93, -1.244131388, "No significance"),
    "beast": (3.477419355, 1.50840862, 155, -4.313205637, "RBFN significantly better"),
    "cartoon": (3.561290323, 1.315338156, 155, -4.152461793, "RBFN significantly better"),
    "female": (3.279220779, 1.261295733, 154, -7.091623851, "RBFN significantly better"),
    "total": (3.439655172, 1.371123332, 464, -8.803144619, "RBFN significantly better"),
}
"""Table 4 (section 6.2): (mean, standard deviation, n, T, outcome at p = 5 %) of the survey's
ratings, 7 = the RNN a lot better, per expression, per character and in total. The
standard deviations are population ones (divisor n), as the user-study chapter shows."""

SURVEY_PARTICIPANTS = 31
"""People who filled in the survey of section 6.2 (15 comparisons each; one left one blank)."""

SURVEY_ALPHA = 0.05
"""The one-sided significance level of section 6.2."""

TABLE_5: dict[str, tuple[int, ...]] = {
    "basic": (1048651, 5703, 6841, 6167, 10868, 8768, 7062, 8390, 10663, 6974),
    "ceil": (891802, 18280, 47399, 46042, 0, 55480, 0, 55588, 0, 13159),
    "floor": (730522, 75674, 29571, 3018, 0, 46268, 0, 67027, 0, 8020),
    "round": (753237, 41483, 40208, 34635, 0, 35125, 3284, 4607, 0, 26881),
}
"""Table 5: how often each weight 0..9 (hundredths) was predicted, per scheme of section 5.3.1."""

TABLE_7: dict[str, tuple[float, ...]] = {
    "basic": (7780604.13, 7900003.796, 7655038.127, 6593696.139, 7239392.751, 37168734.94),
    "ceil": (5683466.318, 5704089.709, 5492787.199, 5705279.616, 5864771.671, 28450394.51),
    "floor": (5436843.346, 6541804.502, 6302987.448, 6125270.35, 5789465.367, 30196371.01),
    "round": (5792150.725, 5850025.553, 5812551.238, 5786614.26, 5589391.962, 28830733.74),
}
"""Table 7: cost of folds 1-5 and their total, per scheme (section 5.3.1)."""

TABLE_8: dict[int, tuple[float, ...]] = {
    400: (5683466.318, 5704089.709, 5492787.199, 5705279.616, 5864771.671, 28450394.51),
    500: (5562748.952, 5615390.359, 5349832.518, 5507647.53, 5620407.067, 27656026.43),
    600: (5436860.988, 5640736.919, 5358872.683, 5571736.256, 5851317.915, 27859524.76),
    700: (5482060.887, 5688504.649, 5290387.419, 5419783.259, 5713453.495, 27594189.71),
    800: (5556786.243, 5496774.978, 5393112.394, 5442388.032, 5925085.587, 27814147.23),
}
"""Table 8: cost of folds 1-5 and total, per number of hidden units (section 5.3.2)."""

TABLE_9: dict[str, tuple[float, ...]] = {
    "all": (5562748.952, 5615390.359, 5349832.518, 5507647.53, 5620407.067, 27656026.43),
    "regions": (5403190.484, 5517102.978, 5375696.701, 5417700.64, 5463940.094, 27177630.9),
    "specific": (5410159.35, 5610214.667, 5397162.133, 5344646.737, 5484514.229, 27246697.12),
}
"""Table 9: cost of folds 1-5 and total with all markers, regions or blendshape-specific markers."""

TABLE_10: dict[int, tuple[float, ...]] = {
    2: (6016944.853, 6232611.156, 5948840.051, 5694297.531, 6776259.75, 30668953.34),
    3: (5895530.354, 6321872.266, 6049797.286, 5894625.699, 6451483.547, 30613309.15),
    4: (6007078.608, 6503549.945, 5974335.737, 5914172.436, 6271859.689, 30670996.41),
    5: (6602804.194, 5827015.801, 6596679.714, 5962720.481, 6710450.312, 31699670.5),
    6: (6263493.461, 6241775.428, 6130323.064, 5815465.337, 6507899.614, 30958956.9),
}
"""Table 10: cost of folds 1-5 and total per number of time steps, LSTM (section 5.3.4)."""

TABLE_11: dict[int, tuple[float, ...]] = {
    2: (5634272.424, 6201277.688, 5873704.137, 5968738.607, 6414541.918, 30092534.77),
    3: (5678768.353, 6226896.96, 5776093.303, 5702272.64, 5871320.809, 29255352.06),
    4: (5721760.22, 6519262.284, 5947293.242, 5935655.741, 5850470.847, 29974442.33),
    5: (5802365.025, 6144524.037, 6169526.911, 6051209.404, 6420663.322, 30588288.7),
    6: (5977380.529, 5950013.954, 5729378.948, 6219247.987, 6049225.055, 29925246.47),
}
"""Table 11: as Table 10, with the BLSTM."""

TABLE_12: dict[int, tuple[float, ...]] = {
    2: (5619324.528, 5712948.795, 5480201.69, 5401026.976, 5648212.773, 27861714.76),
    3: (6029933.583, 5861367.583, 5483060.62, 5460180.882, 5479994.216, 28314536.88),
    4: (5402269.82, 5863302.891, 5783544.931, 5994428.755, 5636433.633, 28679980.03),
    5: (5469583.799, 5829533.647, 5781741.041, 5761764.554, 5922353.468, 28764976.51),
    6: (5649189.306, 5690808.113, 5486707.529, 5651617.831, 5782499.657, 28260822.44),
}
"""Table 12: as Table 10, with the BLSTM and region inputs."""

TABLE_13: dict[int, tuple[float, ...]] = {
    20: (33926263, 34659612, 34219423, 34712443, 33799697),
    100: (28823660, 29113616, 28388691, 29917383, 29402264),
    200: (27861715, 28314537, 28679980, 28764977, 28260822),
}
"""Table 13: total cost per batch size (rows) and time steps 2-6 (columns), BLSTM with regions."""

TABLE_14: dict[int, tuple[float, ...]] = {
    10_000: (5619324.528, 5712948.795, 5480201.69, 5401026.976, 5648212.773, 27861714.76),
    100_000: (5302920.264, 5438516.426, 5322965.262, 5229617.439, 5684327.798, 26978347.19),
}
"""Table 14: cost of folds 1-5 and total per first-stage iterations, BLSTM with regions."""

TABLE_15: dict[int, tuple[float, ...]] = {
    1: (5619324.528, 5712948.795, 5480201.69, 5401026.976, 5648212.773, 27861714.76),
    2: (5348523.833, 5555850.546, 5048976.243, 5328805.524, 5570075.342, 26852231.49),
    3: (5275728.669, 5277182.649, 5718830.63, 5195623.332, 5562368.859, 27029734.14),
    4: (6251702.739, 5848273.384, 6154561.412, 5953054.394, 6603392.139, 30810984.07),
}
"""Table 15: cost of folds 1-5 and total per number of stacked LSTM cells."""

TABLE_16: tuple[float, ...] = (
    5308769.844, 5422952.1, 5424605.167, 5310002.316, 5532376.431, 26998705.86,
)  # fmt: skip
"""Table 16: cost of folds 1-5 and total of the best setup found (section 5.3.9)."""

BEST_SETUP: dict[str, Any] = {
    "scheme": "ceil",
    "direction": "blstm",
    "inputs": "regions",
    "steps": 2,
    "hidden": 700,
    "layers": 2,
    "first_iterations": 100_000,
    "first_batch": 200,
    "second_iterations": 1_000,
    "second_batch": 100,
    "learning_rate": 0.001,
}
"""Section 6: the settings of the thesis's best RNN."""

DROPOUT_SINGLE_FOLD: dict[float, float] = {0.25: 15190723.0155825, 0.5: 10451954.0207968}
"""Section 5.3.5: the cost of one (unnamed) fold with dropout 0.25 and 0.5, BLSTM with regions.

The thesis stopped after one fold because both were two to three times its best result.
"""
