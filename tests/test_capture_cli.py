"""Reading captures (C3D, TRC, CSV, IEMOCAP text) and the ``retarget`` command, end to end."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pygltflib
import pytest
import trimesh
from raw_c3d import write_raw_c3d
from scipy.spatial.transform import Rotation

from retarget_lib import synth
from retarget_lib.capture import CaptureError, read_capture, read_mapping, remove_head_motion
from retarget_lib.characters import load_character, scan_controls
from retarget_lib.export import (
    LIVE_LINK_FACE,
    WeightsFileError,
    fill_untracked,
    live_link_controls,
    live_link_matrix,
    read_weights_csv,
    write_c3d,
    write_live_link_csv,
    write_weights_csv,
)
from retarget_lib.facekit import ARKIT_NAMES, CONTROL
from retarget_lib.iemocap import Mocap, write_mocap
from retarget_lib.markers import BLENDSHAPES, MARKERS, neutral_layout
from retarget_lib.rig import Rig, read_rig

ROOT = Path(__file__).resolve().parents[1]
VALIDATOR = Path(sys.prefix) / "node" / "node_modules" / "gltf-validator"


@pytest.fixture(scope="module")
def take() -> Mocap:
    mocap, _, _ = synth.simulate(6.0, seed=3)
    return mocap


def _csv(path: Path, mocap: Mocap, names=MARKERS, scale: float = 1.0, decimals: int = 4) -> Path:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["frame", "time", *(f"{n}_{a}" for n in names for a in "xyz")])
        for i in range(len(mocap)):
            xyz = mocap.xyz[i] * scale
            w.writerow(
                [
                    i + 1,
                    f"{mocap.time[i]:.6f}",
                    *("" if np.isnan(v) else f"{v:.{decimals}f}" for v in xyz.ravel()),
                ]
            )
    return path


def _trc(
    path: Path, mocap: Mocap, names=MARKERS, units: str = "mm", decimals: int | None = None
) -> Path:
    """A TRC file of ``mocap`` under ``names``, in ``units`` (its millimetres converted)."""
    scale, usual = {"mm": (1.0, 4), "cm": (0.1, 5), "m": (0.001, 7)}[units]
    decimals = usual if decimals is None else decimals
    lines = [
        "PathFileType\t4\t(X/Y/Z)\ttake.trc",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits",
        f"{mocap.fps:g}\t{mocap.fps:g}\t{len(mocap)}\t{len(names)}\t{units}",
        "Frame#\tTime\t" + "\t\t\t".join(names),
        "\t\t" + "\t".join(f"{a}{k + 1}" for k in range(len(names)) for a in "XYZ"),
    ]
    for i in range(len(mocap)):
        xyz = mocap.xyz[i].ravel() * scale
        vals = "\t".join("" if np.isnan(v) else f"{v:.{decimals}f}" for v in xyz)
        lines.append(f"{i + 1}\t{mocap.time[i]:.6f}\t{vals}")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_c3d_round_trip_agrees_with_the_c3d_package(tmp_path, take):
    import c3d

    path = write_c3d(tmp_path / "take.c3d", take)
    back = read_capture(path)
    np.testing.assert_allclose(back.xyz, take.xyz, atol=1e-3, equal_nan=True)
    assert back.fps == take.fps and back.names == MARKERS
    with path.open("rb") as handle:  # the pure-Python reader, independently
        reader = c3d.Reader(handle)
        labels = [label.strip() for label in reader.point_labels]
        frames = np.array([points[:, :3] for _, points, _ in reader.read_frames()])
        residual = np.array([points[:, 3] for _, points, _ in reader.read_frames()])
    assert labels == list(MARKERS) and reader.point_rate == take.fps
    ok = residual >= 0
    np.testing.assert_allclose(frames[ok], back.xyz[ok], atol=1e-3)
    assert not ok[np.isnan(take.xyz).any(axis=2)].any()  # a gap is invalid in both readers


@pytest.mark.slow
def test_a_c3d_longer_than_its_header_counts_is_read_whole(tmp_path, take):
    n = 0xFFFF + 500  # more frames than the C3D header's 16 bits count (ezc3d stops at 65,535)
    xyz = np.tile(take.xyz, (n // len(take) + 1, 1, 1))[:n]
    frame = np.arange(1, n + 1)
    long = Mocap(frame, (frame - 1) / 120.0, xyz)
    back = read_capture(write_c3d(tmp_path / "long.c3d", long))
    assert len(back) == n
    np.testing.assert_allclose(back.xyz[-600:], xyz[-600:], atol=1e-3, equal_nan=True)


def test_units_from_the_file_or_given(tmp_path, take):
    metres = write_c3d(tmp_path / "m.c3d", take, units="m")
    np.testing.assert_allclose(read_capture(metres).xyz, take.xyz, atol=1e-3, equal_nan=True)
    with pytest.raises(CaptureError, match=r"m\.c3d: in mm the face measures .* wrong units"):
        read_capture(metres, units="mm")  # a face 1000 times too small
    big = _csv(tmp_path / "big.csv", take, scale=1000.0)
    with pytest.raises(CaptureError, match=r"big\.csv: in mm the face measures"):
        read_capture(big, units="mm")  # a face 1000 times too large
    with pytest.raises(CaptureError, match="does not say its units"):
        read_capture(big)


def test_trc_csv_and_iemocap_text_read_alike(tmp_path, take):
    trc = read_capture(_trc(tmp_path / "take.trc", take))
    csv_ = read_capture(_csv(tmp_path / "take.csv", take), units="mm")
    txt = read_capture(write_mocap(tmp_path / "take.txt", take))
    for got in (trc, csv_, txt):
        np.testing.assert_allclose(got.xyz, take.xyz, atol=1e-4, equal_nan=True)
        assert got.fps == pytest.approx(take.fps, rel=1e-4)


def _trc_lines(path: Path, take: Mocap) -> list[str]:
    """The lines of a TRC of ``take`` with six decimals (exact enough to compare at 1e-6)."""
    return _trc(path, take, decimals=6).read_text().splitlines()


def test_trc_as_capture_systems_write_it(tmp_path, take):
    lines = _trc_lines(tmp_path / "take.trc", take)
    want = take.xyz.copy()
    header, rows = lines[:5], lines[5:]
    # Motion Analysis: a frame where every marker is lost is its number and time only, and a
    # row leaves out the empty cells at its end (here the last marker's, and the last two's)
    rows[10] = "\t".join(rows[10].split("\t")[:2])
    want[10] = np.nan
    rows[11] = "\t".join(rows[11].split("\t")[:-3])
    want[11, -1] = np.nan
    variants = {
        "dropped.trc": "\n".join(header + rows) + "\n",
        "crlf.trc": "\r\n".join(header + rows) + "\r\n",
        "type3.trc": "\n".join([header[0].replace("\t4\t", "\t3\t"), *header[1:], *rows]),
        # OpenSim writes a blank line before the first frame; editors leave some at the end
        "blanks.trc": "\n".join([*header, "", *rows, "", ""]),
        # frames numbered from 0
        "zero.trc": "\n".join(
            header + [f"{int(r.split(chr(9))[0]) - 1}\t" + r.split("\t", 1)[1] for r in rows]
        ),
    }
    for name, text in variants.items():
        (tmp_path / name).write_text(text, newline="")
        got = read_capture(tmp_path / name)
        np.testing.assert_allclose(got.xyz, want, atol=1e-6, equal_nan=True, err_msg=name)
        assert got.fps == take.fps and len(got) == len(take), name
    # fields separated by blanks (no gap can be written so: every cell is a number)
    full = [" ".join(line.split("\t")) for line in _trc_lines(tmp_path / "full.trc", take)]
    solid = [r for r in full[5:] if "  " not in r]  # the rows with no lost marker
    renumbered = [f"{k + 1} " + r.split(" ", 1)[1] for k, r in enumerate(solid)]
    spaced = "\n".join([*full[:2], full[2].replace(str(len(take)), str(len(solid)))])
    (tmp_path / "spaces.trc").write_text(spaced + "\n" + "\n".join(full[3:5] + renumbered))
    keep = [k for k, r in enumerate(full[5:]) if "  " not in r]
    got = read_capture(tmp_path / "spaces.trc")
    np.testing.assert_allclose(got.xyz, take.xyz[keep], atol=1e-6)
    # a frame number left out is a frame with every marker lost: the rows keep their times
    (tmp_path / "skips.trc").write_text("\n".join(header + rows[:20] + rows[23:]))
    got = read_capture(tmp_path / "skips.trc")
    assert len(got) == len(take) and np.isnan(got.xyz[20:23]).all()
    np.testing.assert_allclose(got.xyz[23:], want[23:], atol=1e-6, equal_nan=True)


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        (lambda h, r: [*h, *r, "", "end of take"], r"bad\.trc, line 727: not a frame \('end of"),
        (lambda h, r: [*h, *r, "end of take"], r"bad\.trc, line 726: not a frame"),
        (
            lambda h, r: [*h, *r[:5], "", *r[5:]],
            r"bad\.trc, line 11: a blank line among the frames",
        ),
        (lambda h, r: [*h, *r[:3], r[3] + "\t1.0"], r"bad\.trc, line 9: 168 fields, expected"),
        # a row cut inside a marker's three cells (a file cut short, most likely)
        (lambda h, r: [*h, *r[:3], "\t".join(r[3].split("\t")[:-2])], r"line 9: 165 fields"),
        # without tabs a row must hold every marker: a lost one would shift the rest
        (lambda h, r: [*h, " ".join(r[0].split("\t")[:-3])], r"line 6: 164 fields.*without tabs"),
        (lambda h, r: [*h, "nan\t" + r[0].split("\t", 1)[1]], r"line 6: frame number 'nan' is not"),
        (lambda h, r: [*h, r[1], r[0]], r"bad\.trc, line 7: frame number 1 after frame 2"),
        (lambda h, r: [*h, *r[:100]], r"bad\.trc: truncated: the header declares 720 frames"),
        (lambda h, r: [h[0].replace("\t4\t", "\t2\t"), *h[1:], *r], r"line 1: PathFileType 2"),
        (lambda h, r: ["Frame#", *h[1:], *r], r"line 1: a TRC file starts with PathFileType"),
        (lambda h, r: [*h[:3], "Frame#\tTime", h[4], *r], r"line 4: no marker names"),
        (
            lambda h, r: [*h, r[0], "9000\t" + r[1].split("\t", 1)[1]],
            r"frames 1 to 9000 in only 2 rows",
        ),
    ],
)
def test_a_trc_that_cannot_be_trusted_is_refused_by_its_line(tmp_path, take, lines, message):
    text = _trc_lines(tmp_path / "take.trc", take)
    (tmp_path / "bad.trc").write_text("\n".join(lines(text[:5], text[5:])) + "\n")
    with pytest.raises(CaptureError, match=message):
        read_capture(tmp_path / "bad.trc")


@pytest.mark.parametrize("processor", ["intel", "dec", "mips"])
@pytest.mark.parametrize(("scale", "scalars"), [(-1.0, False), (0.01, False), (-1.0, True)])
def test_c3d_of_every_processor_and_storage_reads_alike(tmp_path, take, processor, scale, scalars):
    short = take.take(slice(0, 90))
    path = write_raw_c3d(tmp_path / "t.c3d", short.xyz, MARKERS, 120.0, processor=processor,
                         scale=scale, scalars=scalars)  # fmt: skip
    got = read_capture(path)
    np.testing.assert_allclose(
        got.xyz, short.xyz, atol=0.006 if scale > 0 else 1e-4, equal_nan=True
    )
    assert got.fps == 120.0 and len(got) == 90


def test_c3d_as_capture_systems_write_it(tmp_path, take):
    import c3d

    short = take.take(slice(0, 90))
    want = short.xyz.copy()
    gaps = np.zeros((90, len(MARKERS)), bool)
    gaps[10:14, MARKERS.index("LLID")] = True  # residual -1: the point is invalid
    want[gaps] = np.nan
    variants = {
        # more labels than POINT:USED, as the c3d.org samples have
        "labels.c3d": dict(labels=[*MARKERS, "EXTRA1", "EXTRA2"]),
        # labels past the first group in POINT:LABELS2
        "labels2.c3d": dict(labels2_from=30),
        # header frame fields that disagree with POINT:FRAMES, which counts
        "header.c3d": dict(header_frames=(1, 1000)),
    }
    for name, extra in variants.items():
        labels = extra.pop("labels", MARKERS)
        path = write_raw_c3d(tmp_path / name, short.xyz, labels, 120.0, invalid=gaps, **extra)
        got = read_capture(path)
        np.testing.assert_allclose(got.xyz, want, atol=1e-4, equal_nan=True, err_msg=name)
        with path.open("rb") as handle, warnings.catch_warnings():  # the pure-Python reader
            warnings.simplefilter("ignore")  # (which warns of what it finds odd) agrees
            assert sum(1 for _ in c3d.Reader(handle).read_frames()) == len(got), name
    # the points cut short of what POINT:FRAMES declares
    whole = write_raw_c3d(tmp_path / "whole.c3d", short.xyz, MARKERS, 120.0).read_bytes()
    (tmp_path / "cut.c3d").write_bytes(whole[: len(whole) - 20 * 55 * 16])
    with pytest.raises(CaptureError, match=r"cut\.c3d: truncated: POINT:FRAMES declares 90 frames"):
        read_capture(tmp_path / "cut.c3d")
    mips = write_raw_c3d(tmp_path / "m.c3d", short.xyz, MARKERS, 120.0, processor="mips")
    (tmp_path / "mcut.c3d").write_bytes(mips.read_bytes()[: -20 * 55 * 16])
    with pytest.raises(CaptureError, match=r"mcut\.c3d: truncated: POINT:FRAMES declares 90"):
        read_capture(tmp_path / "mcut.c3d")
    (tmp_path / "text.c3d").write_text("not a C3D file\n" * 100)
    with pytest.raises(
        CaptureError, match=r"text\.c3d: not a readable C3D file \(ezc3d: .*c3d package"
    ):
        read_capture(tmp_path / "text.c3d")
    short_labels = write_raw_c3d(tmp_path / "few.c3d", short.xyz, MARKERS[:40], 120.0)
    with pytest.raises(
        CaptureError, match=r"few\.c3d: POINT:LABELS .* names 40 markers, the data holds 55"
    ):
        read_capture(short_labels)


def test_two_subjects_in_one_c3d(tmp_path, take):
    short = take.take(slice(0, 60))
    both = np.concatenate([short.xyz, short.xyz * 1.1 + [800.0, 0.0, 0.0]], axis=1)
    labels = [f"Alice:{n}" for n in MARKERS] + [f"Bob:{n}" for n in MARKERS]
    path = write_raw_c3d(tmp_path / "two.c3d", both, labels, 120.0, subjects=("Alice", "Bob"))
    with pytest.raises(
        CaptureError, match=r"two\.c3d: 2 subjects \(Alice, Bob\); pick one with --subject"
    ):
        read_capture(path)
    np.testing.assert_allclose(
        read_capture(path, subject="Bob").xyz, both[:, 55:], atol=1e-3, equal_nan=True
    )
    with pytest.raises(CaptureError, match=r"--subject Carol: its subjects are Alice, Bob"):
        read_capture(path, subject="Carol")
    info = _retarget("info", str(path))
    assert info.returncode == 0, info.stderr
    assert (
        "110 markers" in info.stdout
        and "subjects: Alice, Bob (pick one with --subject)" in info.stdout
    )
    assert "layout: not one `retarget solve` reads as it is" in info.stdout
    chosen = _retarget("info", str(path), "--subject", "Alice")
    assert (
        "layout: IEMOCAP's 53 face markers and 2 of its 2 head markers; `retarget solve` reads it"
        in chosen.stdout
    )


def test_a_subjects_prefix_is_ended_by_a_colon_once():
    from retarget_lib.capture import _prefixed

    assert _prefixed("AliceLBRO1", ["Alice"]) == "Alice:LBRO1"
    assert _prefixed("Alice:LBRO1", ["Alice"]) == "Alice:LBRO1"  # already there
    assert _prefixed("Alice:LBRO1", ["Alice:"]) == "Alice:LBRO1"
    assert _prefixed("ABX", ["A", "AB"]) == "AB:X"  # the longest prefix counts
    assert _prefixed("LBRO1", ["Bob"]) == "LBRO1"


def test_info_describes_a_capture_that_is_not_a_face(tmp_path):
    body = ["LASI", "RASI", "LPSI", "RPSI", "LKNE", "RKNE", "LANK", "RANK"]
    xyz = np.random.default_rng(3).normal(0.0, 300.0, (50, len(body), 3))
    xyz[5:9, 2] = np.nan
    path = write_raw_c3d(tmp_path / "walk.c3d", xyz, body, 100.0)
    info = _retarget("info", str(path))
    assert info.returncode == 0, info.stderr
    assert "walk.c3d: 50 frames at 100 fps (0.5 s), 8 markers, in mm" in info.stdout
    assert "markers: LASI, RASI, LPSI, RPSI, LKNE, RKNE, LANK, RANK" in info.stdout
    assert "missing marker-frames: 1.00 % (most: LPSI 8.00 %)" in info.stdout
    assert "not a facial capture in IEMOCAP's layout" in info.stdout
    out = tmp_path / "walk.csv"
    done = _retarget("solve", str(path), "-o", str(out))
    assert done.returncode == 2 and "none of its 8 markers (LASI, RASI" in done.stderr
    assert "not a facial capture" in done.stderr and not out.exists()


def test_other_marker_names_through_a_mapping(tmp_path, take):
    theirs = [f"sub_{n.lower()}" for n in MARKERS]
    path = _csv(tmp_path / "theirs.csv", take, names=theirs)
    with pytest.raises(CaptureError, match=r"none of its 55 markers \(sub_ch1, .*--mapping"):
        read_capture(path, units="mm")
    (tmp_path / "map.json").write_text(json.dumps(dict(zip(theirs, MARKERS, strict=True))))
    toml = "[markers]\n" + "\n".join(f'{t} = "{n}"' for t, n in zip(theirs, MARKERS, strict=True))
    (tmp_path / "map.toml").write_text(toml)
    for mapping in (tmp_path / "map.json", tmp_path / "map.toml"):
        np.testing.assert_allclose(
            read_capture(path, units="mm", mapping=mapping).xyz, take.xyz, atol=1e-4, equal_nan=True
        )
    (tmp_path / "bad.json").write_text(json.dumps({"sub_ch1": "CHIN"}))
    with pytest.raises(
        CaptureError, match=r"bad\.json: 'sub_ch1' maps to 'CHIN', which is not an IEMOCAP marker"
    ):
        read_mapping(tmp_path / "bad.json")
    extra = {**dict(zip(theirs, MARKERS, strict=True)), "nosuch": "LHD"}
    extra.pop("sub_lhd")
    with pytest.raises(CaptureError, match="names markers the file does not have: nosuch"):
        read_capture(path, units="mm", mapping=extra)


def test_bad_files_are_named(tmp_path, take):
    without = [n for n in MARKERS if n != "Mou3"]
    sub = Mocap(
        take.frame,
        take.time,
        take.xyz[:, [MARKERS.index(n) for n in without]],
        tuple(without),
        take.fps,
    )
    with pytest.raises(
        CaptureError, match=r"missing\.csv: 1 of the 53 IEMOCAP face markers are missing: Mou3"
    ):
        read_capture(_csv(tmp_path / "missing.csv", sub, names=without), units="mm")
    lost = take.xyz.copy()
    lost[:, MARKERS.index("LBRO2")] = np.nan
    with pytest.raises(CaptureError, match=r"marker LBRO2 is missing \(NaN\) in every frame"):
        read_capture(
            write_c3d(tmp_path / "lost.c3d", Mocap(take.frame, take.time, lost, MARKERS, take.fps))
        )
    whole = write_c3d(tmp_path / "whole.c3d", take).read_bytes()
    (tmp_path / "cut.c3d").write_bytes(whole[: len(whole) // 3])
    with pytest.raises(
        CaptureError, match=r"cut\.c3d: truncated: POINT:FRAMES declares 720 frames"
    ):
        read_capture(tmp_path / "cut.c3d")
    (tmp_path / "empty.trc").write_text("")
    with pytest.raises(CaptureError, match=r"empty\.trc: the file is empty"):
        read_capture(tmp_path / "empty.trc")
    with pytest.raises(CaptureError, match=r"unknown capture format '\.bvh'"):
        read_capture(tmp_path / "take.bvh")


def test_head_motion_is_removed_with_the_head_markers(take):
    angle = np.linspace(0.0, 0.25, len(take))
    c, s = np.cos(angle), np.sin(angle)
    rot = np.zeros((len(take), 3, 3))
    rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1], rot[:, 2, 2] = c, -s, s, c, 1.0
    moved = (
        np.einsum("tij,tmj->tmi", rot, take.xyz) + np.array([4.0, -2.0, 1.0]) * angle[:, None, None]
    )
    back = remove_head_motion(Mocap(take.frame, take.time, moved, MARKERS, take.fps))
    np.testing.assert_allclose(back.xyz, remove_head_motion(take).xyz, atol=1e-9, equal_nan=True)
    np.testing.assert_allclose(np.nan_to_num(back.xyz[:, MARKERS.index("TNOSE")]), 0.0, atol=1e-9)


def test_weights_csv_is_exact_to_its_decimals(tmp_path):
    w = np.random.default_rng(0).random((50, 14))
    path = write_weights_csv(tmp_path / "w.csv", np.arange(50) / 120, w)
    back = np.loadtxt(path, delimiter=",", skiprows=1)
    assert path.read_text().splitlines()[0] == ",".join(("time", *BLENDSHAPES))
    assert np.abs(back[:, 1:] / 100 - w).max() <= 0.5e-6 + 1e-12
    with pytest.raises(ValueError, match="weights must lie in"):
        write_weights_csv(tmp_path / "bad.csv", np.arange(2), np.full((2, 14), 1.5))
    assert not (tmp_path / "bad.csv").exists()


def _retarget(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "retarget_lib.cli", *args], capture_output=True, text=True, cwd=ROOT
    )


@pytest.mark.slow
def test_the_command_solves_a_c3d_into_csv_and_glb(tmp_path, take):
    capture = write_c3d(tmp_path / "take.c3d", take)
    info = _retarget("info", str(capture))
    assert info.returncode == 0 and f"{len(take)} frames at 120 fps" in info.stdout
    out_csv, out_glb = tmp_path / "take.csv", tmp_path / "take.glb"
    done = _retarget(
        "solve", str(capture), "-o", str(out_csv), "-o", str(out_glb), "--head-removed"
    )
    assert done.returncode == 0, done.stderr
    table = np.loadtxt(out_csv, delimiter=",", skiprows=1)
    assert table.shape == (len(take), 15) and 0 <= table[:, 1:].min() and table[:, 1:].max() <= 100
    np.testing.assert_allclose(table[:, 0], take.time, atol=1e-6)
    gltf = pygltflib.GLTF2().load(str(out_glb))
    mesh = gltf.meshes[0]
    assert mesh.extras["targetNames"] == list(BLENDSHAPES) and len(mesh.primitives[0].targets) == 14
    sampler = gltf.animations[0].samplers[0]
    assert gltf.accessors[sampler.input].count == len(take)
    assert gltf.accessors[sampler.output].count == 14 * len(take)
    assert gltf.animations[0].channels[0].target.path == "weights"
    scene = trimesh.load(out_glb)
    assert len(scene.geometry) == 1 and next(iter(scene.geometry.values())).vertices.shape[1] == 3


@pytest.mark.skipif(shutil.which("node") is None or not VALIDATOR.is_dir(),
                    reason="the Khronos glTF validator (node and .venv/node, from scripts/setup.sh --browser) is not installed")  # fmt: skip
@pytest.mark.slow
def test_the_glb_passes_the_khronos_validator(tmp_path, take):
    capture = write_c3d(tmp_path / "take.c3d", take.take(slice(0, 120)))
    out = tmp_path / "take.glb"
    assert _retarget("solve", str(capture), "-o", str(out), "--character", "human").returncode == 0
    env = {**os.environ, "NODE_PATH": str(VALIDATOR.parent)}
    report = subprocess.run(["node", str(ROOT / "tests" / "gltf_validate.js"), str(out)],
                            capture_output=True, text=True, env=env)  # fmt: skip
    result = json.loads(report.stdout)
    assert report.returncode == 0 and result["errors"] == 0 and result["warnings"] == 0, result


@pytest.mark.slow
def test_bad_input_exits_2_and_leaves_no_output(tmp_path, take):
    (tmp_path / "empty.c3d").write_bytes(b"")
    out = tmp_path / "x.csv"
    done = _retarget("solve", str(tmp_path / "empty.c3d"), "-o", str(out))
    assert done.returncode == 2 and "empty.c3d: the file is empty" in done.stderr
    capture = write_c3d(tmp_path / "take.c3d", take)
    done = _retarget("solve", str(capture), "-o", str(tmp_path / "x.bvh"))
    assert done.returncode == 2 and "extension must be one of" in done.stderr
    done = _retarget("solve", str(capture), "-o", str(out), "--neutral-frame", str(len(take) + 5))
    assert done.returncode == 2 and f"frames 1 to {len(take)}" in done.stderr
    lines = _trc_lines(tmp_path / "take.trc", take)
    (tmp_path / "junk.trc").write_text("\n".join([*lines, "", "exported by hand"]) + "\n")
    done = _retarget("solve", str(tmp_path / "junk.trc"), "-o", str(out))
    assert done.returncode == 2 and f"junk.trc, line {len(lines) + 2}: not a frame" in done.stderr
    assert not out.exists() and not list(tmp_path.glob(".x.csv*"))
    assert _retarget("--help").returncode == 0


def test_live_link_face_csv_has_the_apps_layout_and_reads_back(tmp_path):
    controls = np.random.default_rng(1).random((300, 53))
    controls[:, CONTROL["browInnerUp_R"]] = controls[:, CONTROL["browInnerUp_L"]]  # one ARKit shape
    controls[:, CONTROL["cheekPuff_R"]] = controls[:, CONTROL["cheekPuff_L"]]
    path = write_live_link_csv(tmp_path / "take.csv", np.arange(300) / 120, controls)
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    assert header[:2] == ["Timecode", "BlendshapeCount"] and len(header) == 63  # the app's
    assert header[2:5] == ["EyeBlinkLeft", "EyeLookDownLeft", "EyeLookInLeft"]
    assert header[53] == "TongueOut" and header[-1] == "RightEyeRoll"
    first, last = lines[1].split(","), lines[-1].split(",")
    # frames on the app's base of 60 a second, whatever the take's rate: 120 fps halves them
    assert first[:2] == ["00:00:00:00.000", "61"] and last[0] == "00:00:02:29.500"
    assert (
        lines[2].split(",")[0] == "00:00:00:00.500"
        and lines[121].split(",")[0] == "00:00:01:00.000"
    )
    assert float(first[2]) == pytest.approx(controls[0, CONTROL["eyeBlink_L"]], abs=1e-8)
    column = dict(
        zip(LIVE_LINK_FACE, np.array([r.split(",")[2:] for r in lines[1:]], float).T, strict=True)
    )
    np.testing.assert_allclose(
        column["BrowInnerUp"], controls[:, CONTROL["browInnerUp_L"]], atol=1e-8
    )
    assert not column["TongueOut"].any() and not column["HeadYaw"].any()
    time, back, names = read_weights_csv(path)  # the frames at the app's base of 60
    assert names == ARKIT_NAMES
    np.testing.assert_allclose(time, np.arange(300) / 120, atol=1e-9)
    np.testing.assert_allclose(back, controls, atol=1e-8)
    kept = live_link_controls(np.eye(53) @ live_link_matrix())  # what the layout keeps of each
    inner = [CONTROL["browInnerUp_L"], CONTROL["browInnerUp_R"]]
    np.testing.assert_allclose(kept[np.ix_(inner, inner)], 0.5)
    assert np.trace(kept) == 53 - 4 * 0.5
    with pytest.raises(ValueError, match=r"controls \(T, 53\)"):
        write_live_link_csv(tmp_path / "bad.csv", np.arange(3), np.zeros((2, 53)))


def test_a_weights_csv_that_cannot_be_read_names_the_file_and_line(tmp_path):
    path = write_weights_csv(tmp_path / "w.csv", np.arange(4) / 120, np.full((4, 14), 0.5))
    time, back, names = read_weights_csv(path)
    assert (
        names == BLENDSHAPES
        and np.allclose(back, 0.5)
        and np.allclose(time, np.arange(4) / 120, atol=1e-6)
    )
    lines = path.read_text().splitlines()
    (tmp_path / "short.csv").write_text("\n".join([*lines[:3], "0.5,1,2"]) + "\n")
    with pytest.raises(
        WeightsFileError, match=r"short\.csv, line 4: 3 values where the header has 15"
    ):
        read_weights_csv(tmp_path / "short.csv")
    (tmp_path / "head.csv").write_text("t,a,b\n1,2,3\n")
    with pytest.raises(WeightsFileError, match=r"head\.csv, line 1: expected the header"):
        read_weights_csv(tmp_path / "head.csv")
    (tmp_path / "word.csv").write_text("\n".join([lines[0], "0," + ",".join(["x"] * 14)]) + "\n")
    with pytest.raises(WeightsFileError, match=r"word\.csv, line 2: could not convert"):
        read_weights_csv(tmp_path / "word.csv")
    live = write_live_link_csv(tmp_path / "live.csv", np.arange(5) / 30, np.zeros((5, 53)))
    assert read_weights_csv(live)[0][-1] == pytest.approx(4 / 30)  # under a second: the app's base
    assert read_weights_csv(live, fps=30.0)[0][-1] == pytest.approx(8 / 30)  # --fps overrides it


def _accessor(gltf: pygltflib.GLTF2, index: int) -> np.ndarray:
    """The float32 values of a ``.glb``'s accessor ``index``."""
    acc = gltf.accessors[index]
    view = gltf.bufferViews[acc.bufferView]
    offset = view.byteOffset + (acc.byteOffset or 0)
    return np.frombuffer(gltf.binary_blob(), dtype="<f4", count=acc.count, offset=offset)


def _app_take(tmp_path: Path, rows: int = 240) -> tuple[list[str], np.ndarray]:
    """The lines of a Live Link Face CSV of ``rows`` frames at 60 fps, and its controls."""
    controls = np.random.default_rng(2).uniform(0.1, 0.9, (rows, 53))
    controls[:, CONTROL["browInnerUp_R"]] = controls[:, CONTROL["browInnerUp_L"]]
    controls[:, CONTROL["cheekPuff_R"]] = controls[:, CONTROL["cheekPuff_L"]]
    path = write_live_link_csv(
        tmp_path / "app.csv", np.arange(rows) / 60, controls, "17:21:38:03.000"
    )
    return path.read_text().splitlines(), controls


def test_live_link_face_files_as_the_app_writes_them(tmp_path):
    lines, controls = _app_take(tmp_path)
    assert lines[1].startswith("17:21:38:03.000,61,") and lines[58].startswith("17:21:39:00.000,")
    old = [lines[0].replace("BlendshapeCount", "BlendShapeCount"), *lines[1:]]  # older apps
    (tmp_path / "old.csv").write_text("\n".join(old) + "\n")
    for name in ("app.csv", "old.csv"):
        time, back, names = read_weights_csv(tmp_path / name)
        assert names == ARKIT_NAMES
        np.testing.assert_allclose(time - time[0], np.arange(240) / 60, atol=1e-9)
        np.testing.assert_allclose(back, controls, atol=1e-8)
    # tracking lost for three frames (the app writes the timecode and a count of 0), two frames
    # dropped (their timecodes skip), and ARKit's overshoot of 1.0033 on one value
    rows = [r.split(",") for r in lines[1:]]
    for k in (50, 51, 52):
        rows[k] = [rows[k][0], "0"]
    column = 2 + LIVE_LINK_FACE.index("JawOpen")
    rows[100][column] = "1.0033"
    kept = [r for k, r in enumerate(rows) if k not in (150, 151)]
    text = "\n".join([lines[0], *(",".join(r) for r in kept)]) + "\n"
    (tmp_path / "real.csv").write_text(text)
    with pytest.warns(UserWarning, match=r"real\.csv: 1 values in 1 frames lay just outside 0-1"):
        time, back, _ = read_weights_csv(tmp_path / "real.csv")
    assert len(time) == 238 and np.isnan(back[50:53]).all() and not np.isnan(back[53:]).any()
    assert back[100, CONTROL["jawOpen"]] == 1.0
    np.testing.assert_allclose(time[150] - time[149], 3 / 60)  # the dropped frames' time kept
    filled, lost = fill_untracked(time, back)
    assert lost == 3
    np.testing.assert_allclose(filled[51], (back[49] + back[53]) / 2, atol=1e-9)  # interpolated
    held, _ = fill_untracked(time[50:], back[50:])  # lost at the start: held at the first tracked
    np.testing.assert_allclose(held[:3], np.repeat(back[53:54], 3, axis=0))
    # beyond the slack, out of order, or never tracked: refused, naming the file and the line
    rows[100][column] = "1.2"
    (tmp_path / "far.csv").write_text("\n".join([lines[0], *(",".join(r) for r in rows)]))
    with pytest.raises(WeightsFileError, match=r"far\.csv: weights must lie in 0-1"):
        read_weights_csv(tmp_path / "far.csv")
    swapped = [lines[0], lines[2], lines[1], *lines[3:]]
    (tmp_path / "order.csv").write_text("\n".join(swapped))
    with pytest.raises(WeightsFileError, match=r"order\.csv, line 3: its timecode does not come"):
        read_weights_csv(tmp_path / "order.csv")
    (tmp_path / "lost.csv").write_text(
        "\n".join([lines[0], "17:21:38:03.000,0", "17:21:38:04.000,0"])
    )
    with pytest.raises(WeightsFileError, match=r"lost\.csv: the app lost the face in every frame"):
        read_weights_csv(tmp_path / "lost.csv")


def test_live_link_face_files_of_before_and_the_apps_rotations(tmp_path):
    from retarget_lib.export import LIVE_LINK_SHAPES

    assert LIVE_LINK_FACE[LIVE_LINK_SHAPES - 1] == "TongueOut"
    lines, controls = _app_take(tmp_path, rows=150)
    rows = [r.split(",") for r in lines[1:]]
    for r in rows:  # the head turned: its rotations are negative, and not weights
        r[2 + LIVE_LINK_FACE.index("HeadYaw")] = "-0.3"
    (tmp_path / "turned.csv").write_text("\n".join([lines[0], *(",".join(r) for r in rows)]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing clipped
        np.testing.assert_allclose(
            read_weights_csv(tmp_path / "turned.csv")[1], controls, atol=1e-8
        )
    # this library's files of before: frames counted at the take's own rate (30 here)
    old = [lines[0]] + [
        f"00:00:{k // 30:02d}:{k % 30:02d}.000," + r.split(",", 1)[1]
        for k, r in enumerate(lines[1:91])
    ]
    (tmp_path / "old.csv").write_text("\n".join(old))
    time, _, _ = read_weights_csv(tmp_path / "old.csv")
    np.testing.assert_allclose(time, np.arange(90) / 30, atol=1e-9)
    thesis = write_weights_csv(tmp_path / "w.csv", np.arange(4) / 120, np.full((4, 14), 0.5))
    text = thesis.read_text().splitlines()
    (tmp_path / "back.csv").write_text("\n".join([text[0], text[1], text[3], text[2], text[4]]))
    with pytest.raises(WeightsFileError, match=r"back\.csv, line 4: its time does not come after"):
        read_weights_csv(tmp_path / "back.csv")


def test_timecodes_count_sixty_a_second_from_the_start_given():
    from retarget_lib.export import live_link_timecodes

    assert live_link_timecodes(np.array([0.0, 1 / 120, 0.5, 1.0, 3600.0])) == [
        "00:00:00:00.000", "00:00:00:00.500", "00:00:00:30.000", "00:00:01:00.000",
        "01:00:00:00.000",
    ]  # fmt: skip
    assert live_link_timecodes(np.array([0.0, 1 / 60]), "00:59:59:59.000") == [
        "00:59:59:59.000", "01:00:00:00.000",
    ]  # fmt: skip
    with pytest.raises(ValueError, match="its frames run from 00 to 59"):
        live_link_timecodes(np.zeros(1), "00:00:00:60.000")
    with pytest.raises(ValueError, match="start timecode: timecode '1:2' is not HH:MM:SS:FF"):
        live_link_timecodes(np.zeros(1), "1:2")


@pytest.mark.slow
def test_render_keeps_the_apps_dropped_frames_and_fills_its_lost_ones(tmp_path):
    lines, _ = _app_take(tmp_path, rows=120)
    rows = [r.split(",") for r in lines[1:]]
    rows[10] = [rows[10][0], "0"]
    kept = [r for k, r in enumerate(rows) if k not in (60, 61)]
    (tmp_path / "take.csv").write_text("\n".join([lines[0], *(",".join(r) for r in kept)]) + "\n")
    out = tmp_path / "take.glb"
    done = _retarget("render", str(tmp_path / "take.csv"), "-o", str(out))
    assert done.returncode == 0, done.stderr
    assert "118 frames at 60 fps; 1 frames where the app lost the face interpolated" in done.stderr
    gltf = pygltflib.GLTF2().load(str(out))
    sampler = gltf.animations[0].samplers[0]
    keys = _accessor(gltf, sampler.input)
    np.testing.assert_allclose(keys[59:61], [59 / 60, 62 / 60], atol=1e-6)  # the gap kept
    assert not np.isnan(_accessor(gltf, sampler.output)).any()
    bad = _retarget("render", str(tmp_path / "take.csv"), "--start-timecode", "0:0", "-o", str(out))
    assert bad.returncode == 2 and "--start-timecode" in bad.stderr


@pytest.mark.slow
def test_arkit_shapes_give_live_link_face_csv_and_a_glb_of_53_targets(tmp_path, take):
    capture = write_c3d(tmp_path / "take.c3d", take.take(slice(0, 480)))
    out_csv, out_glb = tmp_path / "arkit.csv", tmp_path / "arkit.glb"
    done = _retarget(
        "solve", str(capture), "--shapes", "arkit", "-o", str(out_csv), "-o", str(out_glb)
    )
    assert done.returncode == 0, done.stderr
    time, controls, names = read_weights_csv(out_csv)
    assert names == ARKIT_NAMES and controls.shape == (480, 53) and controls.max() > 0.05
    np.testing.assert_allclose(time, take.time[:480], atol=1e-6)
    mesh = pygltflib.GLTF2().load(str(out_glb)).meshes[0]
    assert mesh.extras["targetNames"] == list(ARKIT_NAMES) and len(mesh.primitives[0].targets) == 53
    done = _retarget(
        "solve", str(capture), "--shapes", "arkit", "--character", "human", "-o", str(out_glb)
    )
    assert done.returncode == 2 and "exist on 'scan' only" in done.stderr
    again = _retarget("render", str(out_csv), "-o", str(tmp_path / "back.glb"))
    assert again.returncode == 0, again.stderr
    back = pygltflib.GLTF2().load(str(tmp_path / "back.glb"))
    assert back.meshes[0].extras["targetNames"] == list(ARKIT_NAMES)
    assert back.accessors[back.animations[0].samplers[0].output].count == 480 * 53


@pytest.mark.slow
def test_the_solve_with_a_ridge_of_the_scan_controls_is_the_cli_s(tmp_path, take):
    from retarget_lib.capture import clean_upright
    from retarget_lib.cli import ARKIT_RIDGE, neutral_frame
    from retarget_lib.solve import solve

    short = take.take(slice(0, 240))
    out = tmp_path / "a.csv"
    done = _retarget("solve", str(write_c3d(tmp_path / "t.c3d", short)), "--head-removed",
                     "--shapes", "arkit", "-o", str(out), "-q")  # fmt: skip
    assert done.returncode == 0 and done.stderr == ""
    face = clean_upright(short).face
    ch = scan_controls()
    rig = Rig.from_character(
        face[neutral_frame(face)], ch.marker_deltas(), ch.marker_positions(), ch.names
    )
    expected = live_link_controls(solve(face, rig, ridge=ARKIT_RIDGE) @ live_link_matrix())
    np.testing.assert_allclose(read_weights_csv(out)[1], expected, atol=2e-3)  # C3D's float32


def _calibration_take() -> tuple[Mocap, dict[str, list[int]], Rig]:
    """The human character's rig held in each pose, its rig, and the held frames as 1-based spans.

    Each pose is held for 40 frames and reached from the last in 90 (a face
    cannot jump, and the cleaning would take a jump for a fault).
    """
    character = load_character("human")
    rig = Rig.from_character(
        neutral_layout()[:53], character.marker_deltas(), character.marker_positions()
    )
    held = [np.zeros(14)] + [np.eye(14)[i] for i in range(14)]
    ramp = np.linspace(0.0, 1.0, 90, endpoint=False)[:, None]
    parts, poses = [], {}
    for i, (name, w) in enumerate(zip(("neutral", *BLENDSHAPES), held, strict=True)):
        if i:
            parts.append(held[i - 1] + ramp * (w - held[i - 1]))
        start = sum(len(p) for p in parts)
        parts.append(np.tile(w, (40, 1)))
        poses[name] = [start + 1, start + 40]
    weights = np.concatenate(parts)
    head = np.tile(neutral_layout()[53:], (len(weights), 1, 1))
    xyz = np.concatenate([rig.reconstruct(weights), head], axis=1)
    frame = np.arange(1, len(xyz) + 1)
    return Mocap(frame, (frame - 1) / 120, xyz), poses, rig


@pytest.mark.slow
def test_calibrate_writes_the_rig_that_solve_reads(tmp_path, take):
    capture = write_c3d(tmp_path / "take.c3d", take.take(slice(0, 600)))
    rig_file, direct, via = tmp_path / "rig.npz", tmp_path / "direct.csv", tmp_path / "via.csv"
    assert _retarget("calibrate", str(capture), "-o", str(rig_file), "-q").returncode == 0
    rig, about = read_rig(rig_file)
    assert (
        rig.names == BLENDSHAPES and about["from"] == "character" and about["character"] == "scan"
    )
    frame = about["frame"]
    assert frame["onto"] == "the scan character" and np.shape(frame["rotation"]) == (3, 3)
    assert frame["summary"].startswith("face turned ")
    assert _retarget("solve", str(capture), "-o", str(direct), "-q").returncode == 0
    assert (
        _retarget("solve", str(capture), "--rig", str(rig_file), "-o", str(via), "-q").returncode
        == 0
    )
    np.testing.assert_allclose(read_weights_csv(via)[1], read_weights_csv(direct)[1], atol=1e-4)
    turn = Rotation.from_euler("xz", [90.0, 30.0], degrees=True).as_matrix()  # Z up, 30° off
    part = take.take(slice(0, 600))
    turned = Mocap(part.frame, part.time, part.xyz @ turn.T + [800.0, 300.0, 0.0], part.names, part.fps)  # fmt: skip
    again = tmp_path / "turned.csv"
    moved = _retarget("solve", str(write_c3d(tmp_path / "turned.c3d", turned)), "--rig",
                      str(rig_file), "-o", str(again))  # fmt: skip
    assert moved.returncode == 0 and "aligned to the rig's neutral" in moved.stderr
    np.testing.assert_allclose(read_weights_csv(again)[1], read_weights_csv(direct)[1], atol=5e-3)
    bad = _retarget("solve", str(capture), "--rig", str(tmp_path / "none.npz"), "-o", str(via))
    assert bad.returncode == 2 and "none.npz: no such file" in bad.stderr


TURNED_WRITERS = {
    ".txt": lambda path, mocap: write_mocap(path, mocap),  # every number exact
    ".c3d": write_c3d,  # float32: about 0.1 µm a metre from the origin
    ".trc": lambda path, mocap: _trc(path, mocap, decimals=6),
    ".csv": lambda path, mocap: _csv(path, mocap, decimals=6),
}


def _cleaning_decisions(path: Path) -> np.ndarray:
    """``(T, 55, 3)``: which values the command's cleaning replaced, in the take's upright frame."""
    from retarget_lib.capture import upright
    from retarget_lib.clean import clean

    mocap = read_capture(path, units="mm", fps=120.0)
    if path.suffix != ".txt":
        mocap = remove_head_motion(mocap)
    turn = upright(mocap.face)
    moved = Mocap(mocap.frame, mocap.time, turn.apply(mocap.xyz), mocap.names, mocap.fps)
    return clean(moved)[1].changed


def _solved(path: Path, capsys, *extra: str) -> tuple[np.ndarray, str]:
    """The weights (Unity's 0-100) ``retarget solve`` writes for ``path``, and its summary."""
    from retarget_lib.cli import main

    out = path.with_name(path.name + ".weights.csv")
    units = ["--units", "mm", "--fps", "120"] if path.suffix == ".csv" else []
    assert main(["solve", str(path), "-o", str(out), *units, *extra]) == 0
    return np.loadtxt(out, delimiter=",", skiprows=1)[:, 1:], capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("suffix", list(TURNED_WRITERS))
def test_a_take_turned_and_moved_at_random_gets_the_same_weights(tmp_path, take, suffix, capsys):
    """In every format the command reads, a turned, shifted take solves to the original's weights.

    The thesis's cleaning replaces a value that steps 0.5 mm or more in a frame;
    where the file's own rounding moves a step across that line, the two takes
    are cleaned differently on that frame. Every other frame agrees to 0.5 on
    the 0-100 scale, and such frames are at most 1 % of the take.
    """
    rng = np.random.default_rng(list(TURNED_WRITERS).index(suffix))
    turn = Rotation.random(random_state=rng).as_matrix()
    shift = rng.uniform(-1000.0, 1000.0, 3)
    turned = Mocap(take.frame, take.time, take.xyz @ turn.T + shift, take.names, take.fps)
    original = TURNED_WRITERS[suffix](tmp_path / f"original{suffix}", take)
    moved = TURNED_WRITERS[suffix](tmp_path / f"turned{suffix}", turned)
    (want, said), (got, says) = _solved(original, capsys), _solved(moved, capsys)
    same = ~(_cleaning_decisions(original) != _cleaning_decisions(moved)).any(axis=(1, 2))
    assert same.mean() >= 0.99
    assert np.abs(got - want)[same].max() < 0.5
    assert "aligned to the scan character" in said and "face turned" in says
    assert (
        said.split("neutral frame ")[1].split(";")[0]
        == says.split("neutral frame ")[1].split(";")[0]
    )


@pytest.mark.slow
def test_a_mirrored_take_is_refused_naming_the_markers(tmp_path, take):
    flipped = Mocap(take.frame, take.time, take.xyz * [-1.0, 1.0, 1.0], take.names, take.fps)
    out = tmp_path / "mirror.csv"
    done = _retarget("solve", str(write_c3d(tmp_path / "mirror.c3d", flipped)), "-o", str(out))
    assert done.returncode == 2 and not out.exists()
    assert "mirror.c3d: the mean face fits IEMOCAP's layout only as its mirror image" in done.stderr
    assert "LC1/RC1" in done.stderr and "fix the file or the --mapping" in done.stderr


@pytest.mark.slow
def test_calibrate_from_held_poses_recovers_the_rig(tmp_path):
    mocap, poses, truth = _calibration_take()
    capture = write_c3d(tmp_path / "calib.c3d", mocap)
    spans = tmp_path / "poses.json"
    spans.write_text(json.dumps(poses))
    out = tmp_path / "rig.npz"
    done = _retarget(
        "calibrate", str(capture), "--head-removed", "--poses", str(spans), "-o", str(out)
    )
    assert done.returncode == 0, done.stderr
    rig, about = read_rig(out)
    assert about["from"] == "poses"
    np.testing.assert_allclose(rig.neutral, truth.neutral, atol=1e-3)  # C3D's float32
    np.testing.assert_allclose(rig.deltas, truth.deltas, atol=2e-3)
    for broken, message in (
        ({k: v for k, v in poses.items() if k != "smile"}, "no frames for smile"),
        ({**poses, "grin": [1, 2]}, "unknown pose 'grin'"),
        ({**poses, "frown": 5}, "pose 'frown': 5 is not a [first, last] pair"),
        ({**poses, "smile": [5, 10_000]}, "pose 'smile': [5, 10000] is not a [first, last] pair of frames between 1 and 1860"),
    ):  # fmt: skip
        spans.write_text(json.dumps(broken))
        done = _retarget(
            "calibrate", str(capture), "--head-removed", "--poses", str(spans), "-o", str(out)
        )
        assert done.returncode == 2 and "poses.json: " in done.stderr and message in done.stderr, (
            done.stderr
        )


@pytest.mark.slow
def test_the_rbfn_command_retargets_with_the_books_rbfn(tmp_path, take):
    capture = write_c3d(tmp_path / "take.c3d", take.take(slice(0, 360)))
    out = tmp_path / "rbfn.csv"
    done = _retarget("rbfn", str(capture), "-o", str(out), "--scale", "unit")
    assert done.returncode == 0, done.stderr
    assert "by the RBFN" in done.stderr
    _, weights, names = read_weights_csv(out)
    assert names == BLENDSHAPES and weights.shape == (360, 14) and weights.std(axis=0).max() > 0.01


EXTRAS_MODULES = ("pyrender", "jupyter_book", "sphinx_exercise", "ipykernel", "nbclient", "nbformat",
                  "pytest", "nbval", "hypothesis", "mypy", "playwright", "pygltflib")  # fmt: skip
"""What ``pip install .`` does not bring: the book's and the tests' extras, and pyrender
(installed by the set-up with --no-deps)."""


@pytest.mark.slow
def test_the_command_needs_none_of_the_extras(tmp_path, take):
    """``pip install .`` gives a working command: run it with the extras' modules unimportable."""
    capture = write_c3d(tmp_path / "take.c3d", take.take(slice(0, 240)))
    blocker = (
        "import sys, importlib.abc\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        f"        if name.split('.')[0] in {EXTRAS_MODULES!r}:\n"
        "            raise ImportError(f'{name} is blocked: not installed by pip install .')\n"
        "sys.meta_path.insert(0, Block())\n"
        "from retarget_lib.cli import main\n"
        "raise SystemExit(main(sys.argv[1:]))\n"
    )

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-c", blocker, *args], capture_output=True, text=True, cwd=ROOT)  # fmt: skip

    for command in (["info", str(capture)], ["calibrate", str(capture), "-o", str(tmp_path / "r.npz")],
                    ["solve", str(capture), "-o", str(tmp_path / "a.csv"), "-o", str(tmp_path / "a.glb")],
                    ["solve", str(capture), "--shapes", "arkit", "-o", str(tmp_path / "k.csv")]):  # fmt: skip
        done = run(*command)
        assert done.returncode == 0, (command, done.stderr)
    video = run("solve", str(capture), "-o", str(tmp_path / "a.mp4"))
    assert video.returncode == 1 and "pip install --no-deps pyrender==0.1.45" in video.stderr
    assert (
        "solve:" not in video.stderr and not (tmp_path / "a.mp4").exists()
    )  # refused before solving
