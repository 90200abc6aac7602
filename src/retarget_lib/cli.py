"""The ``retarget`` command: retarget a facial capture onto a character, from the shell.

Examples::

    retarget info take.c3d
    retarget solve take.c3d -o take.csv             # 14 weights per frame, Unity's 0-100
    retarget solve take.c3d -o take.glb             # the scan character, animated
    retarget solve take.c3d -o take.csv -o take.glb # both from one solve
    retarget solve take.c3d --shapes arkit -o take_arkit.csv  # Live Link Face's CSV
    retarget solve take.trc --units cm --mapping names.toml -o take.csv --scale unit
    retarget solve take.c3d --neutral-frame 120 --character human -o take.mp4
    retarget calibrate take.c3d -o rig.npz          # the rig, to reuse or inspect
    retarget calibrate calib.c3d --poses poses.json -o rig.npz  # from held poses
    retarget solve take.c3d --rig rig.npz -o take.csv
    retarget rbfn take.c3d -o take_rbfn.csv         # the book's RBFN (section 6)
    retarget rnn take.c3d -o take_rnn.csv           # the book's final RNN (section 5.3.9)
    retarget render take.csv --character cartoon -o take.mp4

``solve`` reads the capture (C3D, TRC, CSV or IEMOCAP text; other marker sets
through ``--mapping``), removes head motion with the head markers unless the
file is IEMOCAP's already rotated text, cleans it as section 4.1 of the
thesis does (with its face turned upright, :func:`retarget_lib.capture.clean_upright`),
builds the rig as the thesis builds it (the scan character's blendshapes at
the marker points, on the capture's neutral frame, turned into the capture's
frame by the fit of that frame onto the character's markers,
:func:`retarget_lib.align.fit`) and solves every frame exactly (section 5.1).
The summary says how the face stood against the character; a face that fits
only as a mirror image is refused. The neutral frame is ``--neutral-frame`` or,
by default, the frame nearest the per-coordinate median of the whole take
(a face rests more than it does anything else). The extension of ``-o``
picks the output: ``.csv`` (time and 14 weights), ``.glb`` (a character
with morph targets and the weights as animation) or ``.mp4`` (a preview).
``--shapes arkit`` solves for the face model's 53 ARKit-style controls
instead (with a small ridge, see ``--ridge``) and writes Live Link Face's
CSV, a ``.glb`` with those 53 morph targets, or a preview.

``calibrate`` writes the rig ``solve`` would build, or, with ``--poses``, the
rig of a calibration take in which the actor holds each blendshape; the file
records the fit of the rig's neutral face onto the character (its frame), and
``solve --rig`` aligns a take's neutral frame with the rig's neutral first.
``rbfn`` and ``rnn`` run the book's learned methods, trained on the book's
session, on the capture moved onto that actor's face
(:mod:`retarget_lib.learned`).

Exit status: 0 on success, 2 on bad input (with a message naming the file,
the line or frame, or the marker), 1 on any other failure. An output file is
written whole or not at all.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .align import Alignment, MirrorError, fit
from .capture import (
    FORMATS,
    UNITS_MM,
    CaptureError,
    clean_upright,
    read_capture,
    remove_head_motion,
    upright,
)
from .export import SCALES, WeightsFileError
from .iemocap import Mocap
from .markers import FACE_MARKERS, MARKERS
from .rig import Rig, RigFileError

OUTPUTS = (".csv", ".glb", ".mp4")
"""The output formats of ``retarget solve``, by extension."""

SHAPES = ("thesis", "arkit")
"""What ``--shapes`` solves for: the thesis's 14 blendshapes or the face model's 53 controls."""

ARKIT_RIDGE = 3.0
"""The default ``--ridge`` (mm^2) of ``--shapes arkit``: of 0, 0.3, 1, 3, 10 and 30 it gave
the smallest mean error against the true controls on every 8th frame of the scanned
actor's first dialog (the book page measures it on another dialog)."""

_CHUNK = 8192  # frames per step of the solve's progress bar


class UsageError(ValueError):
    """A command line that asks for something impossible (exit status 2)."""


def neutral_frame(faces: np.ndarray) -> int:
    """The default neutral: the frame whose 53 face markers lie nearest the take's median face.

    The median is taken per coordinate of the take turned :func:`upright`,
    so a take turned in the room picks the same frame.
    """
    turned = upright(faces).apply(faces)
    median = np.median(turned, axis=0)
    return int(np.argmin(np.sqrt(((turned - median) ** 2).sum(axis=2).mean(axis=1))))


def _say(args: argparse.Namespace, line: str) -> None:
    if not args.quiet:
        print(line, file=sys.stderr)


@contextmanager
def _steps(
    args: argparse.Namespace, desc: str, names: Sequence[str]
) -> Iterator[Callable[[], None]]:
    """A tqdm bar of named steps (hidden by ``-q``); calling what it yields ends the current step."""
    from tqdm.auto import tqdm

    with tqdm(total=len(names), desc=desc, unit="step", disable=args.quiet,
              bar_format="{desc}({n_fmt}/{total_fmt}) [{elapsed}]") as bar:  # fmt: skip

        def done() -> None:
            bar.update()
            if bar.n < len(names):
                bar.set_description(f"{desc}: {names[bar.n]}")

        if names:
            bar.set_description(f"{desc}: {names[0]}")
        yield done


def _write_all(
    args: argparse.Namespace,
    outputs: list[Path],
    time_s: np.ndarray,
    weights: np.ndarray,
    fps: float,
) -> None:
    """Write ``weights`` to every ``-o``, a step of a progress bar each."""
    with _steps(args, "write", [out.name for out in outputs]) as step:
        for out in outputs:
            _write(out, args, time_s, weights, fps)
            step()


def _read(args: argparse.Namespace) -> Mocap:
    """The capture as ``--mapping``, ``--units`` and ``--fps`` read it."""
    return read_capture(args.capture, mapping=args.mapping, units=args.units, fps=args.fps,
                        subject=args.subject)  # fmt: skip


def _removes_head(args: argparse.Namespace) -> bool:
    """Whether head motion is to be removed: not with ``--head-removed`` or for IEMOCAP's rotated text."""
    return Path(args.capture).suffix.lower() != ".txt" and not args.head_removed


def _without_head(args: argparse.Namespace, mocap: Mocap) -> Mocap:
    """``mocap`` with head motion removed, where :func:`_removes_head` says so."""
    return remove_head_motion(mocap) if _removes_head(args) else mocap


def _cleaned(args: argparse.Namespace) -> tuple[Mocap, int]:
    """The capture read, with head motion removed, cleaned; and its 0-based neutral frame."""
    head = "removing head motion" if _removes_head(args) else "head motion already removed"
    with _steps(args, "read", ["reading", head, "cleaning"]) as step:
        mocap = _read(args)
        step()
        mocap = _without_head(args, mocap)
        step()
        cleaned = clean_upright(mocap, f"{args.capture}: the mean face")
        step()
    n = neutral_frame(cleaned.face) if args.neutral_frame is None else args.neutral_frame - 1
    if not 0 <= n < len(cleaned):
        raise UsageError(
            f"--neutral-frame {args.neutral_frame}: the capture has frames 1 to {len(cleaned)}"
        )
    return cleaned, n


def _names(shapes: str) -> tuple[str, ...]:
    from .facekit import ARKIT_NAMES
    from .markers import BLENDSHAPES

    return ARKIT_NAMES if shapes == "arkit" else BLENDSHAPES


def _character(args: argparse.Namespace, names: tuple[str, ...]):
    """The character of ``--character`` with the blendshapes ``names``."""
    from .characters import load_character, scan_controls
    from .markers import BLENDSHAPES

    if names == BLENDSHAPES:
        return load_character(args.character)
    if args.character != "scan":
        raise UsageError(
            f"--character {args.character}: the 53 ARKit controls exist on 'scan' only"
        )
    return scan_controls()


def _start_timecode(text: str) -> str:
    """``--start-timecode``, checked before any work (argparse exits 2 naming it otherwise)."""
    from .export import live_link_timecodes

    try:
        live_link_timecodes(np.zeros(1), text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return text


def _character_name(args: argparse.Namespace) -> str:
    """``--character`` as the summaries name it: "the scan character"."""
    return f"the {args.character} character"


def _built_rig(args: argparse.Namespace, face: np.ndarray) -> tuple[Rig, Alignment, str]:
    """The thesis's rig: the character's shapes at the marker points on the neutral ``face``.

    Also the fit of ``face`` onto the character that turned the shapes into
    the capture's frame, and the character's name for the summary.
    """
    character = _character(args, _names(args.shapes))
    name = _character_name(args)
    frame = fit(face, character.marker_positions(), what=f"{args.capture}: the neutral frame",
                onto=f"{name}'s markers")  # fmt: skip
    rig = Rig.from_character(
        face, character.marker_deltas(), character.marker_positions(), character.names, frame
    )
    return rig, frame, name


def _info(args: argparse.Namespace) -> int:
    """Describe any capture the command reads, face or not; then whether ``solve`` can read it."""
    from .capture import read_markers, subjects

    held = read_markers(args.capture, fps=args.fps)
    units = args.units or held.units
    print(f"{args.capture}: {len(held.xyz)} frames at {held.fps:g} fps "
          f"({len(held.xyz) / held.fps:.1f} s), {len(held.names)} markers, "
          f"in {units or 'units the file does not say'}")  # fmt: skip
    print("markers: " + ", ".join(held.names))
    every = subjects(held.names)
    if every:
        print(
            f"subjects: {', '.join(every)}"
            + (" (pick one with --subject)" if len(every) > 1 else "")
        )
    lost = np.isnan(held.xyz).any(axis=2)
    worst = np.argsort(lost.sum(axis=0), kind="stable")[::-1][:5]
    gaps = ", ".join(
        f"{held.names[i]} {100 * lost[:, i].mean():.2f} %" for i in worst if lost[:, i].any()
    )
    print(
        f"missing marker-frames: {100 * lost.mean():.2f} %" + (f" (most: {gaps})" if gaps else "")
    )
    try:
        mocap = _read(args)
    except CaptureError as e:
        print(f"layout: not one `retarget solve` reads as it is: {e}")
        return 0
    head = len(MARKERS) - len(FACE_MARKERS)
    heads = int((~np.isnan(mocap.xyz[:, len(FACE_MARKERS) :]).all(axis=(0, 2))).sum())
    layout = f"IEMOCAP's {len(FACE_MARKERS)} face markers" + (
        f" and {heads} of its {head} head markers" if heads else ", without its head markers"
    )
    renamed = ", renamed by --mapping" if args.mapping else ""
    print(f"layout: {layout}{renamed}; `retarget solve` reads it")
    return 0


class MissingRendererError(RuntimeError):
    """An MP4 asked for where pyrender cannot run (exit status 1, before any work is done)."""


def _check_outputs(outputs: list[Path], allowed: tuple[str, ...] = OUTPUTS) -> None:
    """Refuse an unknown extension, and an ``.mp4`` where pyrender cannot be imported, up front."""
    for out in outputs:
        if out.suffix.lower() not in allowed:
            raise UsageError(f"-o {out}: the extension must be one of {allowed}")
    videos = [out for out in outputs if out.suffix.lower() == ".mp4"]
    if videos:
        from .render import RenderUnavailableError
        from .render.gl import import_pyrender

        try:
            import_pyrender()
        except RenderUnavailableError as e:
            raise MissingRendererError(
                f"-o {videos[0]}: an MP4 preview renders with pyrender, which is missing here: {e}. "
                "scripts/setup.sh installs it; after `pip install .` run "
                "`pip install --no-deps pyrender==0.1.45` (the README says why --no-deps)"
            ) from None


def _calibrate(args: argparse.Namespace) -> int:
    from .capture import read_poses
    from .markers import BLENDSHAPES
    from .rig import write_rig

    _check_outputs([args.output], (".npz",))
    if args.poses is None:
        cleaned, n = _cleaned(args)
        rig, frame, name = _built_rig(args, cleaned.face[n])
        about = {"from": "character", "character": args.character, "neutral_frame": n + 1}
    else:
        if args.shapes != "thesis":
            raise UsageError("--poses: a calibration take holds the thesis's 14 shapes only")
        mocap = _without_head(args, _read(args))
        poses = read_poses(args.poses, len(mocap), BLENDSHAPES)
        try:
            rig = Rig.from_calibration(
                clean_upright(mocap, f"{args.capture}: the mean face"), poses
            )
        except ValueError as e:
            raise UsageError(f"{args.capture}: {e}") from None
        name = _character_name(args)
        frame = fit(rig.neutral, _character(args, BLENDSHAPES).marker_positions(),
                    what=f"{args.capture}: the held neutral", onto=f"{name}'s markers")  # fmt: skip
        about = {"from": "poses", "poses": str(args.poses)}
    line = frame.describe(name)
    about["frame"] = {"onto": name, "summary": line, **frame.as_dict()}
    write_rig(args.output, rig, {"capture": str(args.capture), "shapes": args.shapes, **about})
    _say(args, f"{args.capture} -> {args.output}: a rig of {len(rig.names)} shapes "
               f"({about['from']}); {line}")  # fmt: skip
    return 0


def _retarget(
    args: argparse.Namespace,
    weigh: Callable[[Mocap, int], tuple[np.ndarray, str]],
    by: str = "",
) -> int:
    """Read and clean the capture, ``weigh`` its frames (given the neutral row), write every ``-o``.

    ``weigh`` returns the weights and a line on how the capture was aligned, for the summary.
    """
    outputs = list(args.output)
    _check_outputs(outputs)
    t0 = time.perf_counter()
    cleaned, n = _cleaned(args)
    weights, aligned = weigh(cleaned, n)
    _write_all(args, outputs, cleaned.time, weights, cleaned.fps)
    _say(args, f"{args.capture} -> {', '.join(map(str, outputs))}: {len(cleaned)} frames{by}, "
               f"neutral frame {n + 1}; {aligned}; {time.perf_counter() - t0:.1f} s")  # fmt: skip
    return 0


def _solve(args: argparse.Namespace) -> int:
    from tqdm.auto import tqdm

    from .rig import read_rig
    from .solve import solve

    def weigh(cleaned: Mocap, n: int) -> tuple[np.ndarray, str]:
        faces = cleaned.face
        if args.rig is not None:
            rig, _ = read_rig(args.rig)
            if rig.names != _names(args.shapes):
                if rig.names != _names("arkit"):
                    raise UsageError(
                        f"--rig {args.rig}: its shapes are neither the thesis's nor ARKit's"
                    )
                args.shapes = "arkit"
            frame = fit(faces[n], rig.neutral, what=f"{args.capture}: the neutral frame",
                        onto=f"the neutral of {args.rig}")  # fmt: skip
            faces = frame.apply(faces)  # into the frame the rig was built in
            aligned = frame.describe(f"the rig's neutral ({args.rig})")
        else:
            rig, frame, name = _built_rig(args, faces[n])
            aligned = frame.describe(name)
        ridge = args.ridge
        if ridge is None:
            ridge = ARKIT_RIDGE if args.shapes == "arkit" else 0.0
        weights = np.empty((len(faces), len(rig.names)))
        with tqdm(total=len(faces), unit="frame", desc="solve", disable=args.quiet) as bar:
            for lo in range(0, len(faces), _CHUNK):
                part = slice(lo, lo + _CHUNK)
                weights[part] = solve(faces[part], rig, args.method, ridge=ridge)
                bar.update(len(weights[part]))
        return weights, aligned

    return _retarget(args, weigh)


def _learned(args: argparse.Namespace) -> int:
    from .learned import actor_alignment, learned_weights

    def weigh(cleaned: Mocap, n: int) -> tuple[np.ndarray, str]:
        frame = actor_alignment(cleaned.face[n])
        weights = learned_weights(args.command, cleaned.face, cleaned.face[n], progress=not args.quiet,
                                  note=lambda line: _say(args, line), alignment=frame)  # fmt: skip
        return weights, frame.describe("the training actor")

    return _retarget(args, weigh, f" by the {args.command.upper()}")


def _write(
    out: Path, args: argparse.Namespace, time_s: np.ndarray, weights: np.ndarray, fps: float
) -> None:
    from .export import write_glb, write_live_link_csv, write_weights_csv

    names = _names(args.shapes)
    suffix = out.suffix.lower()
    if suffix == ".csv" and args.shapes == "arkit":
        write_live_link_csv(out, time_s, weights, args.start_timecode)
    elif suffix == ".csv":
        write_weights_csv(out, time_s, weights, args.scale)
    elif suffix == ".glb":
        write_glb(out, _character(args, names), weights, fps, times=time_s)
    else:
        from .cache import written_atomically
        from .render import render_sequence, write_mp4

        step = max(1, round(fps / args.video_fps))
        even = time_s[0] + np.arange(0.0, time_s[-1] - time_s[0] + 0.5 / fps, 1.0 / fps)
        if len(even) != len(time_s) or not np.allclose(even, time_s, rtol=0.0, atol=0.1 / fps):
            weights = np.stack([np.interp(even, time_s, w) for w in weights.T], axis=1)
        frames = render_sequence(_character(args, names), weights[::step], (args.size, args.size),
                                 progress=not args.quiet)  # fmt: skip
        with written_atomically(out) as tmp:
            write_mp4(frames, tmp.with_suffix(".mp4"), fps=fps / step)
            tmp.with_suffix(".mp4").replace(tmp)


def _render(args: argparse.Namespace) -> int:
    from .export import fill_untracked, read_weights_csv
    from .facekit import ARKIT_NAMES

    outputs = list(args.output)
    _check_outputs(outputs, (".mp4", ".glb"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        time_s, weights, names = read_weights_csv(args.weights, args.fps)
    for warning in caught:
        _say(args, f"warning: {warning.message}")
    weights, lost = fill_untracked(time_s, weights)
    args.shapes = "arkit" if names == ARKIT_NAMES else "thesis"
    fps = 1.0 / float(np.median(np.diff(time_s))) if len(time_s) > 1 else args.video_fps
    _write_all(args, outputs, time_s, weights, fps)
    filled = f"; {lost} frames where the app lost the face interpolated" if lost else ""
    _say(args, f"{args.weights} -> {', '.join(map(str, outputs))}: {len(time_s)} frames "
               f"at {fps:.4g} fps{filled}")  # fmt: skip
    return 0


def parser() -> argparse.ArgumentParser:
    """The argument parser of ``retarget`` (its ``--help`` shows the examples)."""
    from .characters import CHARACTERS
    from .solve import METHODS

    top = argparse.ArgumentParser(
        prog="retarget", description="Retarget a facial capture onto a character, from the shell.",
        epilog="examples:\n" + __doc__.split("Examples::\n\n")[1].split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )  # fmt: skip
    sub = top.add_subparsers(dest="command", required=True)

    def capture_options(p: argparse.ArgumentParser, neutral: bool = True) -> None:
        p.add_argument("capture", type=Path, help=f"the capture: {', '.join(FORMATS)}")
        p.add_argument("--mapping", type=Path, help="JSON or TOML: your marker names to IEMOCAP's")
        p.add_argument("--units", choices=tuple(UNITS_MM), help="override the file's units")
        p.add_argument("--fps", type=float, help="frame rate, where the file gives none")
        p.add_argument("--subject", help="the subject whose markers to read (labels Subject:Label), "
                                         "where the file holds several")  # fmt: skip
        if neutral:
            p.add_argument("--neutral-frame", type=int,
                           help="1-based frame of the actor at rest (default: nearest the median face)")  # fmt: skip
            p.add_argument("--head-removed", action="store_true",
                           help="head motion is already removed (IEMOCAP's .txt always is)")  # fmt: skip

    def shape_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("--shapes", choices=SHAPES, default="thesis",
                       help="the thesis's 14 blendshapes (default) or the scan's 53 ARKit controls")  # fmt: skip
        p.add_argument("--character", choices=CHARACTERS, default="scan",
                       help="whose blendshapes build the rig and show in .glb/.mp4 (default scan)")  # fmt: skip

    def output_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("-o", "--output", required=True, action="append", type=Path,
                       help=f"output file ({', '.join(OUTPUTS)}); repeat for several")  # fmt: skip
        p.add_argument("--scale", choices=SCALES, default="unity",
                       help="CSV weights on Unity's 0-100 (default) or 0-1")  # fmt: skip
        p.add_argument("--size", type=int, default=256, help="video frame size in pixels")
        p.add_argument("--video-fps", type=float, default=30.0, help="video frame rate")
        p.add_argument("--start-timecode", default="00:00:00:00.000", metavar="HH:MM:SS:FF.mmm",
                       type=_start_timecode,
                       help="the first frame's timecode in a Live Link Face CSV (default 0; "
                            "frames on the app's base of 60 a second)")  # fmt: skip
        p.add_argument("-q", "--quiet", action="store_true", help="no progress or summary")

    info = sub.add_parser("info", help="markers, frames, rate, units and gaps of a capture")
    capture_options(info, neutral=False)
    info.set_defaults(run=_info)

    calibrate = sub.add_parser("calibrate", help="write the rig of a capture (.npz) for --rig")
    capture_options(calibrate)
    shape_options(calibrate)
    calibrate.add_argument("-o", "--output", required=True, type=Path, help="the rig file (.npz)")
    calibrate.add_argument("--poses", type=Path,
                           help="JSON or TOML: the frames where the actor holds neutral and each of "
                                'the 14 shapes, e.g. {"neutral": [1, 240], "smile": [300, 360], ...}')  # fmt: skip
    calibrate.add_argument("-q", "--quiet", action="store_true", help="no summary")
    calibrate.set_defaults(run=_calibrate)

    solve = sub.add_parser("solve", help="the exact blendshape solve of every frame (thesis 5.1)")
    capture_options(solve)
    shape_options(solve)
    output_options(solve)
    solve.add_argument(
        "--rig", type=Path, help="a rig of `retarget calibrate` instead of building one"
    )
    solve.add_argument("--method", choices=METHODS, default="exact",
                       help="the exact optimum (default) or the thesis's hill climber")  # fmt: skip
    solve.add_argument("--ridge", type=float,
                       help=f"penalty on |w|^2 in mm^2 (default 0; {ARKIT_RIDGE:g} with --shapes arkit)")  # fmt: skip
    solve.set_defaults(run=_solve)

    for name, what in (("rbfn", "the book's RBFN (section 6), trained on the book's session"),
                       ("rnn", "the book's final RNN (section 5.3.9), trained on the book's session")):  # fmt: skip
        learned = sub.add_parser(name, help=what,
                                 epilog="The capture is moved onto the training actor's face first "
                                        "(its displacement from its neutral frame, turned and scaled by the fit of "
                                        "its neutral face onto the actor's).")  # fmt: skip
        capture_options(learned)
        output_options(learned)
        learned.add_argument("--character", choices=CHARACTERS, default="scan",
                             help="for .glb and .mp4 (default scan)")  # fmt: skip
        learned.set_defaults(run=_learned, shapes="thesis")

    render = sub.add_parser("render", help="a weights CSV of `retarget solve` on a character")
    render.add_argument("weights", type=Path,
                        help="CSV written by `retarget solve` (its 14 weights or Live Link Face's layout)")  # fmt: skip
    render.add_argument("--character", choices=CHARACTERS, default="scan", help="default scan")
    render.add_argument("--fps", type=float,
                        help="the frames a second a Live Link Face timecode counts (default: the "
                             "app's 60, or an older file's own)")  # fmt: skip
    output_options(render)
    render.set_defaults(run=_render)
    return top


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``retarget``; returns the exit status (0 success, 2 bad input)."""
    args = parser().parse_args(argv)
    try:
        return int(args.run(args))
    except (CaptureError, UsageError, RigFileError, WeightsFileError, MissingRendererError,
            MirrorError) as e:  # fmt: skip
        print(f"retarget: error: {e}", file=sys.stderr)
        return 1 if isinstance(e, MissingRendererError) else 2


if __name__ == "__main__":
    raise SystemExit(main())
