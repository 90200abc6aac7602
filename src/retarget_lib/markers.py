"""IEMOCAP's facial markers, the thesis's marker regions and its 14 blendshapes.

Everything here is a constant or a small lookup; it is the one place where the
thesis's Table 1 (regions) and Table 2 (blendshape-specific markers) live.

Conventions used across the library:

* ``MARKERS`` lists the 55 markers in the column order of a ``MOCAP_rotated``
  file, spelled as in that file (``Mou1``, ``LBRO1``).
* ``FACE_MARKERS`` is its first 53 entries: the thesis's input (53 x 3 = 159
  numbers per frame). ``LHD`` and ``RHD`` are head markers, used by IEMOCAP
  only for head pose.
* A *feature index* addresses the flattened face frame ``frames.reshape(T, 159)``:
  marker ``m`` (index into ``FACE_MARKERS``) and axis ``a`` (0 = x, 1 = y,
  2 = z) sit at ``3 * m + a``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

MARKERS: tuple[str, ...] = (
    "CH1", "CH2", "CH3", "FH1", "FH2", "FH3",
    "LC1", "LC2", "LC3", "LC4", "LC5", "LC6", "LC7", "LC8",
    "RC1", "RC2", "RC3", "RC4", "RC5", "RC6", "RC7", "RC8",
    "LLID", "RLID", "MH", "MNOSE", "LNSTRL", "TNOSE", "RNSTRL",
    "LBM0", "LBM1", "LBM2", "LBM3", "RBM0", "RBM1", "RBM2", "RBM3",
    "LBRO1", "LBRO2", "LBRO3", "LBRO4", "RBRO1", "RBRO2", "RBRO3", "RBRO4",
    "Mou1", "Mou2", "Mou3", "Mou4", "Mou5", "Mou6", "Mou7", "Mou8",
    "LHD", "RHD",
)  # fmt: skip
"""The 55 markers of a ``MOCAP_rotated`` file, in file order."""

FACE_MARKERS: tuple[str, ...] = MARKERS[:53]
"""The 53 face markers the thesis uses (all but the head markers LHD, RHD)."""

HEAD_MARKERS: tuple[str, ...] = MARKERS[53:]
"""The two head markers, used only for head pose."""

COORD_LABELS: tuple[str, ...] = tuple(
    f"{axis}{number:02d}" for number in [*range(1, 54), 60, 61] for axis in "XYZ"
)
"""The 165 coordinate labels of a file's second header line (head markers are 60 and 61)."""

BLENDSHAPES: tuple[str, ...] = (
    "angry", "frown", "smile", "surprised", "mouth_open", "mouth_narrow",
    "right_eye_squint", "left_eye_squint", "right_eye_closed", "left_eye_closed",
    "right_brow_up", "left_brow_up", "mouth_smile", "mouth_frown",
)  # fmt: skip
"""The 14 blendshapes in the thesis's order (section 5)."""

EXPRESSIONS: tuple[str, ...] = ("angry", "frustrated", "happy", "neutral", "sad")
"""The five expressions the thesis trains and tests on; every other label is ``"other"``."""

REGIONS: dict[str, tuple[str, ...]] = {
    "eyes": ("RC3", "RC7", "RC8", "RLID", "LC3", "LC7", "LC8", "LLID"),
    "mouth": ("CH1", "CH2", "CH3", "Mou1", "Mou5", "Mou6", "Mou7", "Mou8"),
    "brows": (
        "RBM0", "RBM3", "RBRO1", "RBRO2", "RBRO3", "RBRO4",
        "LBM0", "LBM3", "LBRO1", "LBRO2", "LBRO3", "LBRO4",
    ),
}  # fmt: skip
"""Table 1 of the thesis: the markers of the eyes, mouth and brows regions."""

BLENDSHAPE_REGION: dict[str, str] = {
    "angry": "face", "frown": "face", "smile": "face", "surprised": "face",
    "mouth_open": "mouth", "mouth_narrow": "mouth", "mouth_smile": "mouth", "mouth_frown": "mouth",
    "right_eye_squint": "eyes", "left_eye_squint": "eyes",
    "right_eye_closed": "eyes", "left_eye_closed": "eyes",
    "right_brow_up": "brows", "left_brow_up": "brows",
}  # fmt: skip
"""Section 5.3.3: the region each blendshape's RNN sees (``"face"`` = all 53 markers)."""

_XYZ = "xyz"
BLENDSHAPE_MARKERS: dict[str, tuple[tuple[str, str], ...]] = {
    "left_eye_closed": (("LLID", _XYZ),),
    "right_eye_closed": (("RLID", _XYZ),),
    "left_eye_squint": tuple((m, _XYZ) for m in ("LC3", "LC7", "LC8")),
    "right_eye_squint": tuple((m, _XYZ) for m in ("RC3", "RC7", "RC8")),
    "mouth_open": tuple(
        (m, _XYZ) for m in ("CH1", "CH2", "CH3", "Mou1", "Mou5", "Mou6", "Mou7", "Mou8")
    ),
    "mouth_narrow": (("Mou1", "x"), ("Mou5", "x")),
    "mouth_smile": tuple((m, _XYZ) for m in ("Mou1", "Mou2", "Mou4", "Mou5", "Mou6", "Mou8")),
    "mouth_frown": tuple((m, _XYZ) for m in ("Mou1", "Mou2", "Mou4", "Mou5", "Mou6", "Mou8")),
    "left_brow_up": tuple((m, _XYZ) for m in ("LBM0", "LBM3", "LBRO1", "LBRO2", "LBRO3", "LBRO4")),
    "right_brow_up": tuple((m, _XYZ) for m in ("RBM0", "RBM3", "RBRO1", "RBRO2", "RBRO3", "RBRO4")),
}
"""Table 2 of the thesis: (marker, axes) used by each blendshape-specific model.

The four whole-face blendshapes (angry, frown, smile, surprised) are not in
Table 2 and use all 53 markers. ``mouth_narrow`` uses only the x coordinate of
the two mouth corners.
"""

FIGURE1_GROUPS: dict[str, tuple[str, ...]] = {
    "eyes": REGIONS["eyes"],
    "lower": (
        "CH1", "CH2", "CH3", "LC1", "LC2", "LC4", "LC5", "RC1", "RC2", "RC4", "RC5",
        "LNSTRL", "TNOSE", "RNSTRL",
        "Mou1", "Mou2", "Mou3", "Mou4", "Mou5", "Mou6", "Mou7", "Mou8",
    ),
    "upper": (
        "FH1", "FH2", "FH3", "LC6", "RC6", "MH", "MNOSE",
        "LBM0", "LBM1", "LBM2", "LBM3", "RBM0", "RBM1", "RBM2", "RBM3",
        "LBRO1", "LBRO2", "LBRO3", "LBRO4", "RBRO1", "RBRO2", "RBRO3", "RBRO4",
    ),
}  # fmt: skip
"""The colour groups of the thesis's Figure 1: eyes, lower face (nose tip and below), upper face."""

FIGURE1_COLOURS: dict[str, str] = {"eyes": "red", "lower": "green", "upper": "blue"}
"""Figure 1's colours: eyes red, lower face green, upper face blue."""

OTHER_COLOUR = "grey"
"""Colour of markers outside Figure 1's groups (the head markers)."""

_GROUP_OF = {name: group for group, names in FIGURE1_GROUPS.items() for name in names}

EYELID_RULE: tuple[tuple[str, str], ...] = (("LLID", "LC8"), ("RLID", "RC8"))
"""Section 4.1: each eyelid marker and the cheek marker it may never be below."""


# The neutral layout of the procedural actor (and the placement guide of the
# scanned one), in mm: nose tip at the origin, +X to the subject's left,
# +Y backwards, +Z up.
# Midline and left-side markers (x >= 0), in mm. Rounded and symmetrised from
# the averaged real placements in the format reference; right-side markers are
# the mirror images (x negated), listed in _MIRROR.
_LEFT_AND_MIDLINE: dict[str, tuple[float, float, float]] = {
    "CH2": (0, 27, -65), "CH3": (26, 36, -59),
    "FH2": (0, 26, 82), "FH3": (25, 37, 97),
    "LC1": (50, 60, -46), "LC2": (60, 59, -22), "LC3": (62, 52, 24), "LC4": (30, 31, -19),
    "LC5": (44, 33, -2), "LC6": (21, 27, 9), "LC7": (43, 35, 14), "LC8": (18, 30, 22),
    "LLID": (33, 28, 44), "MH": (0, 19, 40), "MNOSE": (0, 12, 22),
    "LNSTRL": (15, 18, 1), "TNOSE": (0, 0, 0),
    "LBM0": (27, 26, 65), "LBM1": (18, 29, 82), "LBM2": (38, 39, 80), "LBM3": (47, 38, 65),
    "LBRO1": (7, 19, 58), "LBRO2": (30, 27, 51), "LBRO3": (48, 33, 53), "LBRO4": (61, 51, 45),
    "Mou3": (0, 18, -22), "Mou4": (11, 19, -23), "Mou5": (28, 34, -35),
    "Mou6": (13, 26, -51), "Mou7": (0, 25, -53),
    "LHD": (50, 56, 126),
}  # fmt: skip

_MIRROR: dict[str, str] = {
    "CH1": "CH3", "FH1": "FH3", "RLID": "LLID", "RNSTRL": "LNSTRL",
    "Mou1": "Mou5", "Mou2": "Mou4", "Mou8": "Mou6", "RHD": "LHD",
    **{f"RC{i}": f"LC{i}" for i in range(1, 9)},
    **{f"RBM{i}": f"LBM{i}" for i in range(4)},
    **{f"RBRO{i}": f"LBRO{i}" for i in range(1, 5)},
}  # fmt: skip


def neutral_layout() -> np.ndarray:
    """The actor's neutral face: ``(55, 3)`` mm in ``MARKERS`` order, TNOSE at the origin."""
    out = np.empty((len(MARKERS), 3))
    for i, name in enumerate(MARKERS):
        if name in _MIRROR:
            x, y, z = _LEFT_AND_MIDLINE[_MIRROR[name]]
            out[i] = (-x, y, z)
        else:
            out[i] = _LEFT_AND_MIDLINE[name]
    return out


def mirror_index() -> np.ndarray:
    """For each marker, the index of its left/right mirror (itself on the midline)."""
    pair = {**_MIRROR, **{v: k for k, v in _MIRROR.items()}}
    return np.array([MARKERS.index(pair.get(n, n)) for n in MARKERS], dtype=np.intp)


class UnknownMarkerError(KeyError):
    """A marker name that is neither canonical nor one of the known spelling variants."""


_CANONICAL = {name.upper(): name for name in MARKERS}


def canonical_name(name: str) -> str:
    """Return the canonical spelling of a marker name.

    Accepts the variants seen in IEMOCAP releases: any letter case (``MOU1``),
    a digit zero for the letter O in the brow markers (``LBR01``), and stray
    surrounding blanks (``"LHD "``).
    """
    key = name.strip().upper()
    if key.startswith(("LBR0", "RBR0")):
        key = key[:3] + "O" + key[4:]
    try:
        return _CANONICAL[key]
    except KeyError:
        raise UnknownMarkerError(
            f"unknown marker name {name!r}; expected one of the 55 IEMOCAP markers "
            f"({', '.join(MARKERS)}) or a known spelling variant"
        ) from None


def marker_index(names: str | list[str] | tuple[str, ...]) -> np.ndarray:
    """Indices into ``MARKERS`` (and so into ``FACE_MARKERS``) of one or more marker names."""
    if isinstance(names, str):
        names = [names]
    return np.array([MARKERS.index(canonical_name(n)) for n in names], dtype=np.intp)


def feature_index(spec: tuple[tuple[str, str], ...] | tuple[str, ...]) -> np.ndarray:
    """Feature indices into a flattened face frame (159 values) for markers or (marker, axes) pairs."""
    out: list[int] = []
    for item in spec:
        marker, axes = (item, _XYZ) if isinstance(item, str) else item
        m = FACE_MARKERS.index(canonical_name(marker))
        out.extend(3 * m + _XYZ.index(a) for a in axes)
    return np.array(out, dtype=np.intp)


def input_features(blendshape: str, inputs: str = "all") -> np.ndarray:
    """Feature indices a model of ``blendshape`` sees.

    ``inputs`` is ``"all"`` (the 159 features), ``"regions"`` (section 5.3.3,
    Table 1) or ``"specific"`` (Table 2).
    """
    if blendshape not in BLENDSHAPES:
        raise ValueError(f"unknown blendshape {blendshape!r}; expected one of {BLENDSHAPES}")
    if inputs == "all":
        return np.arange(3 * len(FACE_MARKERS), dtype=np.intp)
    if inputs == "regions":
        region = BLENDSHAPE_REGION[blendshape]
        if region == "face":
            return np.arange(3 * len(FACE_MARKERS), dtype=np.intp)
        return feature_index(REGIONS[region])
    if inputs == "specific":
        spec = BLENDSHAPE_MARKERS.get(blendshape)
        if spec is None:
            return np.arange(3 * len(FACE_MARKERS), dtype=np.intp)
        return feature_index(spec)
    raise ValueError(f"inputs must be 'all', 'regions' or 'specific', not {inputs!r}")


def marker_group(name: str) -> str:
    """The Figure 1 group of a marker: ``"eyes"``, ``"lower"``, ``"upper"`` or ``"other"``."""
    return _GROUP_OF.get(canonical_name(name), "other")


def marker_colours(names: Sequence[str]) -> list[str]:
    """One colour per marker name, by Figure 1 group (grey for markers in no group)."""
    return [FIGURE1_COLOURS.get(marker_group(n), OTHER_COLOUR) for n in names]
