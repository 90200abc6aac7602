"""Marker lists, the thesis's Tables 1 and 2, and name normalisation."""

from __future__ import annotations

import numpy as np
import pytest

from retarget_lib import markers as mk


def test_counts_and_order():
    assert len(mk.MARKERS) == 55 and len(set(mk.MARKERS)) == 55
    assert mk.FACE_MARKERS == mk.MARKERS[:53]
    assert mk.HEAD_MARKERS == ("LHD", "RHD")
    assert mk.MARKERS[0] == "CH1" and mk.MARKERS[27] == "TNOSE" and mk.MARKERS[52] == "Mou8"
    assert len(mk.COORD_LABELS) == 165
    assert mk.COORD_LABELS[:3] == ("X01", "Y01", "Z01")
    assert mk.COORD_LABELS[-6:] == ("X60", "Y60", "Z60", "X61", "Y61", "Z61")


def test_blendshapes_in_thesis_order():
    assert mk.BLENDSHAPES == (
        "angry", "frown", "smile", "surprised", "mouth_open", "mouth_narrow",
        "right_eye_squint", "left_eye_squint", "right_eye_closed", "left_eye_closed",
        "right_brow_up", "left_brow_up", "mouth_smile", "mouth_frown",
    )  # fmt: skip


def test_table1_regions():
    assert len(mk.REGIONS["eyes"]) == 8 and len(mk.REGIONS["mouth"]) == 8
    assert len(mk.REGIONS["brows"]) == 12
    for names in mk.REGIONS.values():
        assert set(names) <= set(mk.FACE_MARKERS)
    assert set(mk.BLENDSHAPE_REGION) == set(mk.BLENDSHAPES)


def test_table2_specific_markers():
    assert set(mk.BLENDSHAPE_MARKERS) == set(mk.BLENDSHAPES) - {
        "angry",
        "frown",
        "smile",
        "surprised",
    }
    narrow = mk.input_features("mouth_narrow", "specific")
    mou1, mou5 = mk.FACE_MARKERS.index("Mou1"), mk.FACE_MARKERS.index("Mou5")
    assert narrow.tolist() == [3 * mou1, 3 * mou5]  # x coordinates only
    lid = mk.input_features("left_eye_closed", "specific")
    llid = mk.FACE_MARKERS.index("LLID")
    assert lid.tolist() == [3 * llid, 3 * llid + 1, 3 * llid + 2]


def test_input_features_all_regions_specific():
    assert mk.input_features("smile", "all").tolist() == list(range(159))
    assert mk.input_features("smile", "regions").tolist() == list(range(159))  # whole face
    assert mk.input_features("smile", "specific").tolist() == list(range(159))
    assert len(mk.input_features("left_brow_up", "regions")) == 36
    assert len(mk.input_features("mouth_open", "regions")) == 24
    with pytest.raises(ValueError, match="inputs must be"):
        mk.input_features("smile", "pca")
    with pytest.raises(ValueError, match="unknown blendshape"):
        mk.input_features("grin")


def test_figure1_groups_partition_the_face():
    groups = mk.FIGURE1_GROUPS
    members = [m for names in groups.values() for m in names]
    assert sorted(members) == sorted(mk.FACE_MARKERS)
    assert set(groups) == set(mk.FIGURE1_COLOURS)


@pytest.mark.parametrize(
    ("variant", "canonical"),
    [("MOU1", "Mou1"), ("mou8", "Mou8"), ("LBR01", "LBRO1"), ("RBR04", "RBRO4"), ("LHD ", "LHD")],
)
def test_spelling_variants(variant, canonical):
    assert mk.canonical_name(variant) == canonical


def test_unknown_marker_is_named():
    with pytest.raises(mk.UnknownMarkerError, match="NOSE9"):
        mk.canonical_name("NOSE9")


def test_marker_index():
    assert mk.marker_index("TNOSE").tolist() == [27]
    np.testing.assert_array_equal(mk.marker_index(["MOU1", "LBR01"]), [45, 37])


def test_table_1s_regions_lie_where_their_names_say():
    """Each region's markers sit in its band of the face and mirror within it (a swap would not)."""
    layout = mk.neutral_layout()
    z = {
        r: np.array([layout[mk.MARKERS.index(n), 2] for n in names])
        for r, names in mk.REGIONS.items()
    }
    assert z["mouth"].max() < 0 < z["eyes"].min() and z["eyes"].max() < z["brows"].min()
    for names in mk.REGIONS.values():
        mirrored = {
            mk.FACE_MARKERS[j] for j in mk.mirror_index()[[mk.FACE_MARKERS.index(n) for n in names]]
        }
        assert mirrored == set(names)
