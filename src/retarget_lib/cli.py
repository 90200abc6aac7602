"""The ``retarget`` command: retarget a facial capture onto a character, from the shell.

Examples::

    retarget info take.c3d
    retarget solve take.c3d -o take.csv             # 14 weights per frame, Unity's 0-100
    retarget solve take.c3d -o take.glb             # the scan character, animated
    retarget solve take.c3d -o take.csv -o take.glb # both from one solve
    retarget solve take.trc --units cm --mapping names.toml -o take.csv --scale unit
    retarget solve take.c3d --neutral-frame 120 --character human -o take.mp4
    retarget render take.csv --character cartoon -o take.mp4

``solve`` reads the capture (C3D, TRC, CSV or IEMOCAP text; other marker sets
through ``--mapping``), removes head motion with the head markers unless the
file is IEMOCAP's already rotated text, cleans it as section 4.1 of the
thesis does, builds the rig as the thesis builds it (the scan character's
blendshapes at the marker points, on the capture's neutral frame) and solves
every frame exactly (section 5.1). The neutral frame is ``--neutral-frame`` or,
by default, the frame nearest the per-coordinate median of the whole take
(a face rests more than it does anything else). The extension of ``-o``
picks the output: ``.csv`` (time and 14 weights), ``.glb`` (a character
with morph targets and the weights as animation) or ``.mp4`` (a preview).

Exit status: 0 on success, 2 on bad input (with a message naming the file,
the line or frame, or the marker), 1 on any other failure. An output file is
written whole or not at all.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .capture import FORMATS, UNITS_MM, CaptureError, read_capture, remove_head_motion

OUTPUTS = (".csv", ".glb", ".mp4")
"""The output formats of ``retarget solve``, by extension."""


class UsageError(ValueError):
    """A command line that asks for something impossible (exit status 2)."""


def neutral_frame(faces: np.ndarray) -> int:
    """The default neutral: the frame whose 53 face markers lie nearest the take's median face."""
    median = np.median(faces, axis=0)
    return int(np.argmin(np.sqrt(((faces - median) ** 2).sum(axis=2).mean(axis=1))))


def _capture(args: argparse.Namespace):
    mocap = read_capture(args.capture, mapping=args.mapping, units=args.units, fps=args.fps)
    if Path(args.capture).suffix.lower() != ".txt" and not args.head_removed:
        mocap = remove_head_motion(mocap)
    return mocap


def _info(args: argparse.Namespace) -> int:
    from .markers import FACE_MARKERS

    mocap = read_capture(args.capture, mapping=args.mapping, units=args.units, fps=args.fps)
    lost = np.isnan(mocap.xyz).any(axis=2)
    print(f"{args.capture}: {len(mocap)} frames at {mocap.fps:g} fps ({len(mocap) / mocap.fps:.1f} s), "
          f"{len(FACE_MARKERS)} face markers and {len(mocap.names) - len(FACE_MARKERS)} head markers, in mm")  # fmt: skip
    worst = np.argsort(lost.sum(axis=0))[::-1][:5]
    gaps = ", ".join(
        f"{mocap.names[i]} {100 * lost[:, i].mean():.2f} %" for i in worst if lost[:, i].any()
    )
    print(
        f"missing marker-frames: {100 * lost.mean():.2f} %" + (f" (most: {gaps})" if gaps else "")
    )
    return 0


def _solve(args: argparse.Namespace) -> int:
    from .characters import load_character
    from .clean import clean
    from .rig import Rig
    from .solve import solve

    outputs = [Path(o) for o in args.output]
    for out in outputs:
        if out.suffix.lower() not in OUTPUTS:
            raise UsageError(f"-o {out}: the extension must be one of {OUTPUTS}")
    t0 = time.perf_counter()
    mocap = _capture(args)
    cleaned, _ = clean(mocap)
    faces = cleaned.face
    n = neutral_frame(faces) if args.neutral_frame is None else args.neutral_frame - 1
    if not 0 <= n < len(faces):
        raise UsageError(
            f"--neutral-frame {args.neutral_frame}: the capture has frames 1 to {len(faces)}"
        )
    rig_from = load_character("scan")
    rig = Rig.from_character(faces[n], rig_from.marker_deltas(), rig_from.marker_positions())
    weights = solve(faces, rig)
    for out in outputs:
        _write(out, args, cleaned.time, weights, cleaned.fps)
    if not args.quiet:
        print(f"{args.capture} -> {', '.join(map(str, outputs))}: {len(faces)} frames, "
              f"neutral frame {n + 1}, {time.perf_counter() - t0:.1f} s", file=sys.stderr)  # fmt: skip
    return 0


def _write(
    out: Path, args: argparse.Namespace, time_s: np.ndarray, weights: np.ndarray, fps: float
) -> None:
    from .characters import load_character
    from .export import write_glb, write_weights_csv

    suffix = out.suffix.lower()
    if suffix == ".csv":
        write_weights_csv(out, time_s, weights, args.scale)
    elif suffix == ".glb":
        write_glb(out, load_character(args.character), weights, fps)
    else:
        from .render import render_sequence, write_mp4
        from .store import written_atomically

        step = max(1, round(fps / args.video_fps))
        frames = render_sequence(args.character, weights[::step], (args.size, args.size),
                                 progress=not args.quiet)  # fmt: skip
        with written_atomically(out) as tmp:
            write_mp4(frames, tmp.with_suffix(".mp4"), fps=fps / step)
            tmp.with_suffix(".mp4").replace(tmp)


def _render(args: argparse.Namespace) -> int:
    from .markers import BLENDSHAPES

    path = Path(args.weights)
    outputs = [Path(o) for o in args.output]
    for out in outputs:
        if out.suffix.lower() not in (".mp4", ".glb"):
            raise UsageError(f"-o {out}: render writes .mp4 or .glb")
    try:
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        header = path.read_text().splitlines()[0].split(",")
    except (OSError, ValueError, IndexError) as e:
        raise UsageError(f"{path}: not a weights CSV of `retarget solve` ({e})") from None
    if header != ["time", *BLENDSHAPES] or table.shape[1] != 15 or len(table) < 1:
        raise UsageError(f"{path}, line 1: expected the header time,{','.join(BLENDSHAPES)}")
    weights = table[:, 1:] / (100.0 if table[:, 1:].max() > 1.0 else 1.0)
    fps = 1.0 / float(np.median(np.diff(table[:, 0]))) if len(table) > 1 else args.video_fps
    for out in outputs:
        _write(out, args, table[:, 0], weights, fps)
    return 0


def parser() -> argparse.ArgumentParser:
    """The argument parser of ``retarget`` (its ``--help`` shows the examples)."""
    from .characters import CHARACTERS

    top = argparse.ArgumentParser(
        prog="retarget", description="Retarget a facial capture onto a character, from the shell.",
        epilog="examples:\n" + __doc__.split("Examples::\n\n")[1].split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )  # fmt: skip
    sub = top.add_subparsers(dest="command", required=True)

    def capture_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("capture", type=Path, help=f"the capture: {', '.join(FORMATS)}")
        p.add_argument("--mapping", type=Path, help="JSON or TOML: your marker names to IEMOCAP's")
        p.add_argument("--units", choices=tuple(UNITS_MM), help="override the file's units")
        p.add_argument("--fps", type=float, help="frame rate, where the file gives none")

    info = sub.add_parser("info", help="markers, frames, rate, units and gaps of a capture")
    capture_options(info)
    info.set_defaults(run=_info)

    def output_options(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "-o",
            "--output",
            required=True,
            action="append",
            type=Path,
            help=f"output file ({', '.join(OUTPUTS)}); repeat for several",
        )
        p.add_argument("--scale", choices=("unity", "unit"), default="unity",
                       help="CSV weights on Unity's 0-100 (default) or 0-1")  # fmt: skip
        p.add_argument("--character", choices=CHARACTERS, default="scan", help="for .glb and .mp4")
        p.add_argument("--size", type=int, default=256, help="video frame size in pixels")
        p.add_argument("--video-fps", type=float, default=30.0, help="video frame rate")
        p.add_argument("-q", "--quiet", action="store_true", help="no progress or summary")

    solve = sub.add_parser("solve", help="the exact blendshape solve of every frame (thesis 5.1)",
                           epilog="The neutral frame: --neutral-frame, or the frame nearest the median face.")  # fmt: skip
    capture_options(solve)
    output_options(solve)
    solve.add_argument("--neutral-frame", type=int, help="1-based frame of the actor at rest")
    solve.add_argument("--head-removed", action="store_true", help="head motion is already removed")
    solve.set_defaults(run=_solve)

    render = sub.add_parser("render", help="a weights CSV of `retarget solve` on a character")
    render.add_argument("weights", type=Path, help="CSV written by `retarget solve`")
    output_options(render)
    render.set_defaults(run=_render)
    return top


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``retarget``; returns the exit status (0 success, 2 bad input)."""
    args = parser().parse_args(argv)
    try:
        return int(args.run(args))
    except (CaptureError, UsageError) as e:
        print(f"retarget: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
