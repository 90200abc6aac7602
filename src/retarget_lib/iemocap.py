"""Reading and writing IEMOCAP's motion-capture and label files.

The format is described in ``shared/reference/iemocap-format.md``; in short, a
``MOCAP_rotated`` file has two header lines (``Frame# Time`` plus the 55
marker names, then the 165 coordinate labels ``X01 Y01 Z01 ... Z61``) and one
row of 167 space-separated numbers per frame, ``NaN`` where a marker was lost.
Units are millimetres with the nose tip at the origin, 120 frames a second.

Readers are strict: a malformed file raises :class:`~retarget_lib.errors.FormatError`
(a ``ValueError``) naming the file, the line and what was expected there.
Nothing is silently skipped.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import NoReturn

import numpy as np

from .errors import FormatError
from .markers import COORD_LABELS, EXPRESSIONS, MARKERS, UnknownMarkerError, canonical_name

N_MARKERS = len(MARKERS)
N_COLUMNS = 2 + 3 * N_MARKERS
DEFAULT_FPS = 120.0


@dataclass(frozen=True, eq=False)
class Mocap:
    """Marker trajectories of one file.

    Attributes:
        frame: ``(T,)`` int64 frame numbers as written in the file.
        time: ``(T,)`` float64 seconds on the dialog's audio timeline.
        xyz: ``(T, 55, 3)`` float64 millimetres, NaN where a marker is missing.
        names: the 55 marker names (canonical spellings) in column order.
        fps: frames per second (120 for IEMOCAP).
        source: the file it was read from, if any.
    """

    frame: np.ndarray
    time: np.ndarray
    xyz: np.ndarray
    names: tuple[str, ...] = MARKERS
    fps: float = DEFAULT_FPS
    source: Path | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        t = len(self.frame)
        if self.frame.shape != (t,) or self.time.shape != (t,):
            raise ValueError(
                f"frame and time must both have shape (T,), got {self.frame.shape} and {self.time.shape}"
            )
        if self.xyz.shape != (t, len(self.names), 3):
            raise ValueError(
                f"xyz must have shape (T, {len(self.names)}, 3) = ({t}, {len(self.names)}, 3), "
                f"got {self.xyz.shape}"
            )
        if not self.fps > 0:
            raise ValueError(f"fps must be positive, got {self.fps}")

    def __len__(self) -> int:
        return len(self.frame)

    @property
    def face(self) -> np.ndarray:
        """The 53 face markers, ``(T, 53, 3)`` (a view, not a copy)."""
        return self.xyz[:, :53]

    def take(self, index: slice | np.ndarray) -> Mocap:
        """A new Mocap holding the frames selected by a slice, boolean mask or index array."""
        return Mocap(
            frame=self.frame[index],
            time=self.time[index],
            xyz=self.xyz[index],
            names=self.names,
            fps=self.fps,
            source=self.source,
        )

    def replace_xyz(self, xyz: np.ndarray) -> Mocap:
        """A new Mocap with the same frames and times and other marker positions."""
        return Mocap(self.frame, self.time, xyz, self.names, self.fps, self.source)


@dataclass(frozen=True)
class Turn:
    """One labelled turn of an ``EmoEvaluation`` file.

    Attributes:
        start, end: seconds on the dialog's audio timeline.
        name: the turn name, e.g. ``Ses01F_impro01_F000``.
        label: the consensus label (``neu``, ``hap``, ``sad``, ``ang``, ``exc``,
            ``fru``, ``fea``, ``sur``, ``dis``, ``oth`` or ``xxx``).
        valence, arousal, dominance: the dimensional ratings.
        votes: the evaluator lines that follow the turn line, verbatim.
    """

    start: float
    end: float
    name: str
    label: str
    valence: float
    arousal: float
    dominance: float
    votes: tuple[str, ...] = ()

    @property
    def speaker(self) -> str:
        """``"F"`` or ``"M"``: who speaks in this turn (the letter before the turn number)."""
        return self.name.rsplit("_", 1)[-1][0]


# --------------------------------------------------------------------------
# MOCAP_rotated files
# --------------------------------------------------------------------------

_NUMBER = re.compile(rb"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$")
_NAN = re.compile(rb"^[+-]?nan$", re.IGNORECASE)
_FRAME_HEADERS = ("FRAME#", "FRAME")


def _header_names(path: Path, tokens: list[str]) -> tuple[str, ...]:
    """Check header line 1 and return the marker names in column order (canonical spelling)."""
    expected = "'Frame# Time' followed by the 55 marker names"
    if len(tokens) < 2 or tokens[0].upper() not in _FRAME_HEADERS or tokens[1].upper() != "TIME":
        shown = " ".join(tokens[:3])
        raise FormatError(
            path, 1, f"missing or foreign header: expected {expected}, found {shown!r}"
        )
    if len(tokens) != 2 + N_MARKERS:
        raise FormatError(
            path, 1, f"header names {len(tokens) - 2} markers; expected {expected} (57 tokens)"
        )
    try:
        names = tuple(canonical_name(t) for t in tokens[2:])
    except UnknownMarkerError as exc:
        raise FormatError(path, 1, exc.args[0]) from None
    if sorted(names) != sorted(MARKERS):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise FormatError(path, 1, f"marker names repeated: {dup}; expected each of the 55 once")
    return names


def _check_coordinate_labels(path: Path, tokens: list[str], names: tuple[str, ...]) -> None:
    """Check header line 2: X01 Y01 Z01 ... in the column order of line 1."""
    label_of = dict(
        zip(MARKERS, (COORD_LABELS[3 * i : 3 * i + 3] for i in range(N_MARKERS)), strict=True)
    )
    expected = [lab for n in names for lab in label_of[n]]
    got = [t.upper() for t in tokens]
    if got != expected:
        where = next(
            (i for i, (a, b) in enumerate(zip(got, expected, strict=False)) if a != b), None
        )
        if where is None:
            detail = f"{len(got)} labels, expected {len(expected)}"
        else:
            detail = f"token {where + 1} is {tokens[where]!r}, expected {expected[where]!r}"
        raise FormatError(path, 2, f"coordinate labels X01 Y01 Z01 ... Z61 expected: {detail}")


def _parse_rows_slowly(path: Path, lines: list[bytes], first_line: int) -> NoReturn:
    """Walk the rows token by token and raise a FormatError at the first bad one.

    Used only after the fast parser has refused the file, to say exactly where and why.
    """
    for i, line in enumerate(lines):
        lineno = first_line + i
        tokens = line.split()
        if not tokens:
            continue  # a blank line holds no values
        if len(tokens) != N_COLUMNS:
            kind = "truncated row" if len(tokens) < N_COLUMNS else "too many values"
            raise FormatError(
                path,
                lineno,
                f"{kind}: {len(tokens)} values, expected {N_COLUMNS} (frame, time, 55 x 3)",
            )
        for j, tok in enumerate(tokens):
            if _NUMBER.match(tok) or (j >= 2 and _NAN.match(tok)):
                continue
            what = "a frame number" if j == 0 else "a time" if j == 1 else "a number or NaN"
            raise FormatError(
                path, lineno, f"column {j + 1}: {tok.decode(errors='replace')!r} is not {what}"
            )
    # unreachable: the walker finds a fault wherever loadtxt did
    raise FormatError(path, None, "unreadable data rows")  # pragma: no cover, no mutate


def _body_lines(path: Path) -> list[bytes]:
    """The data lines of a file (everything after the two header lines), line ends removed."""
    return path.read_bytes().replace(b"\r\n", b"\n").split(b"\n")[2:]


def _parse_rows(path: Path) -> np.ndarray:
    """Parse the data rows (from line 3 on) into a (T, 167) array.

    numpy's C ``loadtxt`` reads straight from the file (CRLF and trailing
    blanks are fine, blank lines hold no values). When it refuses the text, or
    lets through a value this format does not allow, the slow walker names
    the offending line and token.
    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "input contained no data"
            data = np.loadtxt(
                path, dtype=np.float64, skiprows=2, ndmin=2, comments=None, encoding="latin-1"
            )
    except ValueError:
        data = None
    if data is not None and data.size == 0:
        return np.empty((0, N_COLUMNS))
    if data is None or data.shape[1] != N_COLUMNS or np.isnan(data[:, :2]).any():
        _parse_rows_slowly(path, _body_lines(path), first_line=3)
    return data


def read_mocap(path: str | Path) -> Mocap:
    """Read a ``MOCAP_rotated`` (dialog or per-sentence) file.

    Accepts CRLF line ends, trailing blanks, any letter case of ``NaN`` and the
    marker spelling variants of real releases; columns are reordered into
    ``MARKERS`` order if a file lists the markers in another order.

    Raises:
        FormatError: for an empty file, a missing or foreign header, a row with
            the wrong number of values, a token that is neither a number nor
            ``NaN``, or frame numbers that do not increase.
    """
    path = Path(path)
    with path.open("rb") as f:
        head = [f.readline(), f.readline()]
        more = bool(head[1]) and bool(f.read(1 << 16).strip())
    if not b"".join(head).strip() and not more:
        raise FormatError(path, None, "empty file; expected a MOCAP_rotated header and data rows")
    names = _header_names(path, head[0].decode(errors="replace").split())
    if not head[1].strip():
        raise FormatError(path, 2, "missing second header line (X01 Y01 Z01 ... Z61)")
    _check_coordinate_labels(path, head[1].decode(errors="replace").split(), names)
    data = _parse_rows(path)

    frame = data[:, 0]
    problem = None
    if np.any(frame != np.round(frame)):
        row = int(np.flatnonzero(frame != np.round(frame))[0])
        problem = row, f"frame number {float(frame[row]):g} is not an integer"
    elif len(frame) > 1 and np.any(np.diff(frame) <= 0):
        row = int(np.flatnonzero(np.diff(frame) <= 0)[0]) + 1
        problem = row, "frame numbers must increase from row to row"
    elif np.isinf(data).any():
        row = int(np.flatnonzero(np.isinf(data).any(axis=1))[0])
        problem = row, "infinite value; expected a finite number or NaN"
    if problem is not None:
        raise FormatError(
            path, _line_of_row(_body_lines(path), problem[0], first_line=3), problem[1]
        )

    xyz = data[:, 2:].reshape(len(data), N_MARKERS, 3)
    order = [names.index(m) for m in MARKERS]
    if order != list(range(N_MARKERS)):
        xyz = xyz[:, order]
    time = np.ascontiguousarray(data[:, 1])
    return Mocap(
        frame=frame.astype(np.int64),
        time=time,
        xyz=np.ascontiguousarray(xyz),
        names=MARKERS,
        fps=_estimate_fps(frame, time),
        source=path,
    )


def _line_of_row(lines: list[bytes], row: int, first_line: int) -> int:
    """The file line number of data row ``row`` (0-based), blank lines counted."""
    filled = [i for i, line in enumerate(lines) if line.strip()]
    return first_line + filled[row]


def _estimate_fps(frame: np.ndarray, time: np.ndarray) -> float:
    """Frames per second from the first and last rows (robust to rounded times), to 0.001.

    Uses frame numbers rather than row counts, so skipped frames do not bias it;
    120 when there is a single frame.
    """
    if len(time) < 2 or time[-1] <= time[0]:
        return DEFAULT_FPS
    return round(float(frame[-1] - frame[0]) / float(time[-1] - time[0]), 3)


def write_mocap(path: str | Path, mocap: Mocap, decimals: int | None = None) -> Path:
    """Write ``mocap`` as a ``MOCAP_rotated`` file (LF line ends, canonical marker names).

    With ``decimals=None`` every number is written in its shortest exact form,
    so :func:`read_mocap` gives back identical arrays. An integer rounds time
    and coordinates to that many decimals (files shrink by about half at 4).
    Parent folders are created.
    """
    path = Path(path)
    if mocap.names != MARKERS:
        raise ValueError(
            f"write_mocap: mocap.names must be MARKERS in file order, got {mocap.names}"
        )
    if decimals is not None and (not isinstance(decimals, int) or decimals < 0):
        raise ValueError(f"write_mocap: decimals must be None or an integer >= 0, got {decimals!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    num = "%r" if decimals is None else f"%.{decimals}f"
    row_fmt = "%d " + " ".join([num] * (1 + 3 * N_MARKERS)) + "\n"
    values = np.column_stack([mocap.time, mocap.xyz.reshape(len(mocap), 3 * N_MARKERS)])
    header = "Frame# Time " + " ".join(MARKERS) + "\n" + " ".join(COORD_LABELS) + "\n"
    chunks = [header]
    frames = mocap.frame.tolist()
    for f, row in zip(frames, values.tolist(), strict=True):
        chunks.append(row_fmt % (f, *row))
    text = "".join(chunks).replace("nan", "NaN")
    path.write_text(text, encoding="ascii", newline="\n")
    return path


# --------------------------------------------------------------------------
# EmoEvaluation label files
# --------------------------------------------------------------------------

_TURN = re.compile(
    r"^\[(\d+\.\d+) - (\d+\.\d+)\]\t(\w+)\t(\w+)\t\[(\d+\.\d+), (\d+\.\d+), (\d+\.\d+)\]$"
)
_VOTE = re.compile(r"^[A-Z]+-[A-Z]+\d*:")
EMO_HEADER = "% [START_TIME - END_TIME] TURN_NAME EMOTION [V, A, D]"

LABEL_TO_EXPRESSION = {
    "ang": "angry",
    "fru": "frustrated",
    "hap": "happy",
    "neu": "neutral",
    "sad": "sad",
}
"""IEMOCAP consensus codes of the thesis's five expressions; every other code is ``"other"``."""


def read_emo_evaluation(path: str | Path) -> list[Turn]:
    """Read an ``EmoEvaluation`` file into its labelled turns, in file order.

    A turn line (``[start - end]<TAB>name<TAB>label<TAB>[v, a, d]``) starts a
    turn; the evaluator lines after it (``C-E1:``, ``A-E2:`` ...) are kept
    verbatim in ``Turn.votes``. ``%`` lines are comments and blank lines are
    ignored. Any other line, or a ``[`` line that is not a valid turn line,
    raises :class:`FormatError` with its line number.
    """
    path = Path(path)
    text = path.read_bytes().decode("utf-8", errors="replace")
    if not text.strip():
        raise FormatError(path, None, "empty file; expected EmoEvaluation turn lines")
    turns: list[Turn] = []
    votes: list[str] = []
    pending: tuple[float, float, str, str, float, float, float] | None = None

    def flush() -> None:
        if pending is not None:
            turns.append(Turn(*pending, votes=tuple(votes)))

    for lineno, line in enumerate(text.splitlines(), start=1):
        line = line.rstrip()
        if not line or line.startswith("%"):
            continue
        if line.startswith("["):
            m = _TURN.match(line)
            if m is None:
                raise FormatError(
                    path,
                    lineno,
                    "turn line does not match '[START - END]<TAB>TURN_NAME<TAB>LABEL<TAB>[V, A, D]' "
                    f"(tab separated): {line!r}",
                )
            flush()
            start, end = float(m[1]), float(m[2])
            if end < start:
                raise FormatError(path, lineno, f"turn ends ({end}) before it starts ({start})")
            pending = (start, end, m[3], m[4], float(m[5]), float(m[6]), float(m[7]))
            votes = []
        elif _VOTE.match(line):
            if pending is None:
                raise FormatError(path, lineno, f"evaluator line before any turn line: {line!r}")
            votes.append(line)
        else:
            raise FormatError(
                path,
                lineno,
                f"expected a turn line '[START - END] ...' or an evaluator line, got {line!r}",
            )
    flush()
    if not turns:
        raise FormatError(path, None, "no turn lines found; expected '[START - END] ...' lines")
    return turns


def write_emo_evaluation(path: str | Path, turns: list[Turn] | tuple[Turn, ...]) -> Path:
    """Write turns as an ``EmoEvaluation`` file (the header, then each turn and its votes)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    out = [EMO_HEADER, ""]
    for t in turns:
        out.append(
            f"[{t.start:.4f} - {t.end:.4f}]\t{t.name}\t{t.label}\t"
            f"[{t.valence:.4f}, {t.arousal:.4f}, {t.dominance:.4f}]"
        )
        out.extend(t.votes)
        out.append("")
    path.write_text("\n".join(out) + "\n", encoding="utf-8", newline="\n")
    return path


def expression_of(label: str, merge_excited: bool = False) -> str:
    """The thesis's expression for an IEMOCAP code: one of EXPRESSIONS or ``"other"``.

    ``merge_excited=True`` counts ``exc`` (excited) as happy, as many later works do;
    the thesis does not, so it is off by default.
    """
    if merge_excited and label == "exc":
        return "happy"
    return LABEL_TO_EXPRESSION.get(label, "other")


def label_frames(
    time: np.ndarray,
    turns: list[Turn] | tuple[Turn, ...],
    *,
    merge_excited: bool = False,
    speaker: str | None = None,
) -> np.ndarray:
    """Label each frame with the expression of the turn that covers its time.

    Args:
        time: ``(T,)`` frame times in seconds (``Mocap.time``).
        turns: the dialog's labelled turns.
        merge_excited: count ``exc`` as happy (off by default, as in the thesis).
        speaker: ``None`` uses every labelled turn, as the thesis's description
            does; ``"F"`` or ``"M"`` keeps only that speaker's turns (for
            example the marker-wearing actor's own).

    Returns:
        ``(T,)`` array of str: one of ``EXPRESSIONS`` or ``"other"``. A frame
        outside every turn is ``"other"``; so is a frame where overlapping turns
        disagree on the expression.
    """
    if speaker not in (None, "F", "M"):
        raise ValueError(f"speaker must be None, 'F' or 'M', got {speaker!r}")
    time = np.asarray(time, dtype=np.float64)
    names = ("other", *EXPRESSIONS)
    code = np.zeros(len(time), dtype=np.int8)
    conflict = np.zeros(len(time), dtype=bool)
    for t in turns:
        if speaker is not None and t.speaker != speaker:
            continue
        lo = np.searchsorted(time, t.start, side="left")
        hi = np.searchsorted(time, t.end, side="right")
        value = names.index(expression_of(t.label, merge_excited))
        seg = code[lo:hi]
        conflict[lo:hi] |= (seg != 0) & (seg != value)
        seg[seg == 0] = value
    code[conflict] = 0
    return np.array(names, dtype=object)[code].astype(str)


def speaker_frames(
    time: np.ndarray, turns: list[Turn] | tuple[Turn, ...], speaker: str
) -> np.ndarray:
    """``(T,)`` bool: the frames that lie inside a turn of ``speaker`` (``"F"`` or ``"M"``)."""
    if speaker not in ("F", "M"):
        raise ValueError(f"speaker must be 'F' or 'M', got {speaker!r}")
    time = np.asarray(time, dtype=np.float64)
    inside = np.zeros(len(time), dtype=bool)
    for t in turns:
        if t.speaker == speaker:
            inside[
                np.searchsorted(time, t.start, "left") : np.searchsorted(time, t.end, "right")
            ] = True
    return inside


# --------------------------------------------------------------------------
# Sessions in the IEMOCAP folder layout
# --------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Dialog:
    """One dialog of a session: its motion file and, when present, its label file.

    ``mocap`` and ``turns`` read their files on first use and keep the result.
    """

    name: str
    mocap_path: Path
    labels_path: Path | None

    @cached_property
    def mocap(self) -> Mocap:
        """The dialog's ``MOCAP_rotated`` data."""
        return read_mocap(self.mocap_path)

    @cached_property
    def turns(self) -> list[Turn]:
        """The dialog's labelled turns (empty when it has no label file)."""
        return [] if self.labels_path is None else read_emo_evaluation(self.labels_path)

    @property
    def actor(self) -> str:
        """``"F"`` or ``"M"``: who wears the markers (the letter after the session number)."""
        return self.name[5]

    def frame_labels(self, **kwargs: object) -> np.ndarray:
        """:func:`label_frames` for this dialog's frames (keyword arguments passed on)."""
        return label_frames(self.mocap.time, self.turns, **kwargs)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Session:
    """The dialogs found under a root folder, plus the files that could not be paired."""

    root: Path
    dialogs: tuple[Dialog, ...]
    unpaired_labels: tuple[Path, ...] = ()

    def __iter__(self) -> Iterator[Dialog]:
        return iter(self.dialogs)

    def __len__(self) -> int:
        return len(self.dialogs)

    def __getitem__(self, name: str) -> Dialog:
        for d in self.dialogs:
            if d.name == name:
                return d
        raise KeyError(
            f"no dialog {name!r} under {self.root}; have {[d.name for d in self.dialogs]}"
        )


def _label_stem_for(motion_stem: str, label_stems: dict[str, Path]) -> Path | None:
    """The label file of a motion file, allowing the release's ``..._1b`` label oddity."""
    return label_stems.get(motion_stem) or label_stems.get(motion_stem + "b")


def open_session(root: str | Path, sessions: tuple[int, ...] | None = None) -> Session:
    """Find the dialogs of an IEMOCAP release (or of a synthetic session) under ``root``.

    ``root`` may be the release folder (holding ``Session1`` ... ``Session5``),
    one ``SessionN`` folder, or a synthetic session written by
    :mod:`retarget_lib.synth`. Motion files are ``SessionN/dialog/MOCAP_rotated/*.txt``
    and label files ``SessionN/dialog/EmoEvaluation/*.txt``; they are paired
    by dialog name, including the known oddity where ``Ses05M_script01_1b``
    labels the motion file ``Ses05M_script01_1``. A motion file without a
    label file is kept (its ``turns`` are empty); label files without motion
    are listed in ``Session.unpaired_labels`` and a warning names them.

    Args:
        root: the folder to search.
        sessions: restrict to these session numbers (e.g. ``(1,)``).
    """
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"open_session: {root} is not a folder")
    if (root / "dialog").is_dir():
        session_dirs = [root]
    else:
        session_dirs = sorted(p for p in root.glob("Session*") if (p / "dialog").is_dir())
    if sessions is not None:
        session_dirs = [p for p in session_dirs if int(re.sub(r"\D", "", p.name) or -1) in sessions]
    dialogs: list[Dialog] = []
    unpaired: list[Path] = []
    for sdir in session_dirs:
        motion = {p.stem: p for p in sorted((sdir / "dialog" / "MOCAP_rotated").glob("*.txt"))}
        labels = {p.stem: p for p in sorted((sdir / "dialog" / "EmoEvaluation").glob("*.txt"))}
        used: set[Path] = set()
        for stem, mpath in motion.items():
            lpath = _label_stem_for(stem, labels)
            if lpath is not None:
                used.add(lpath)
            dialogs.append(Dialog(stem, mpath, lpath))
        unpaired.extend(p for p in labels.values() if p not in used)
    if not dialogs:
        raise FileNotFoundError(
            f"open_session: no SessionN/dialog/MOCAP_rotated/*.txt files under {root}"
        )
    if unpaired:
        warnings.warn(
            f"open_session: {len(unpaired)} label file(s) without a motion file: "
            + ", ".join(p.name for p in unpaired),
            stacklevel=2,
        )
    return Session(root, tuple(dialogs), tuple(unpaired))
