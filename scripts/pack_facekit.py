"""Derive the copy of the ICT Face Model Light that the library ships.

Run: ``python scripts/pack_facekit.py PATH/ict_face_model.npz`` (the packed
model of ``../shared/data/ict-facekit``). It writes
``src/retarget_lib/assets/ict_face/ict_face_light.npz``: the vertices of the
skin (``face``, ``head_and_neck``), the mouth socket, the teeth and the
eyeballs, the triangles among them, all 53 expression shapes and the 20
identity modes (both rounded to float16: at most 0.01 mm off in
millimetres), the 68 landmarks and the kept regions, re-indexed. The
eye-region shells (lacrimal fluid, blend and occlusion meshes, lashes), the
eye sockets and the gums are left out: nothing in the book needs them. The
same input gives the same bytes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from retarget_lib.facekit import ASSET, KEPT_REGIONS
from retarget_lib.synth.session import save_npz


def pack(source: Path, out: Path) -> Path:
    """Write the subset of ``source`` that the library reads to ``out``."""
    with np.load(source, allow_pickle=False) as z:
        model = {k: z[k] for k in z.files}
    ranges = dict(zip(model["region_names"].tolist(), model["region_ranges"].tolist(), strict=True))
    missing = [r for r in KEPT_REGIONS if r not in ranges]
    if missing:
        raise ValueError(f"{source}: array 'region_names' lacks {missing}")
    keep = np.concatenate([np.arange(ranges[r][0], ranges[r][1] + 1) for r in KEPT_REGIONS])
    new_index = np.full(len(model["neutral"]), -1, dtype=np.int64)
    new_index[keep] = np.arange(len(keep))
    tris = model["triangles"]
    tris = new_index[tris[(new_index[tris] >= 0).all(axis=1)]].astype(np.int32)
    landmarks = new_index[model["landmarks68"]]
    if (landmarks < 0).any():
        raise ValueError(f"{source}: a landmark lies outside the kept regions")
    region_ranges, first = [], 0
    for r in KEPT_REGIONS:
        n = ranges[r][1] - ranges[r][0] + 1
        region_ranges.append((first, first + n - 1))
        first += n
    out.parent.mkdir(parents=True, exist_ok=True)
    save_npz(
        out,
        {
            "neutral": model["neutral"][keep].astype(np.float32),
            "triangles": tris,
            "expression_names": model["expression_names"].astype("U16"),
            "expression_deltas": model["expression_deltas"][:, keep].astype(np.float16),
            "identity_deltas": model["identity_deltas"][:, keep].astype(np.float16),
            "landmarks68": landmarks.astype(np.int32),
            "region_names": np.array(KEPT_REGIONS, dtype="U20"),
            "region_ranges": np.array(region_ranges, dtype=np.int32),
            "source_vertex": keep.astype(np.int32),
        },
    )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("source", type=Path, help="the packed ict_face_model.npz")
    parser.add_argument("--out", type=Path, default=ASSET)
    args = parser.parse_args()
    path = pack(args.source, args.out)
    print(f"{path}: {path.stat().st_size / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
