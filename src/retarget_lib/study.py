"""Run section 6.2's user study on your own renders: blind pairs out, answers back in.

:func:`export_pairs` writes one pair of clips per character and expression to
a folder, in random order, with the two methods on random sides; the answer
key (which method is which option) goes to a separate file that participants
never see. Participants fill in ``answers.csv`` (one row each, one column per
pair, 1..7 on the scale of :data:`retarget_lib.evaluate.LIKERT`, a blank for
no answer). :func:`read_answers` joins that sheet with the key and gives
:class:`~retarget_lib.evaluate.SurveyAnswer` records for
:func:`retarget_lib.evaluate.survey`.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .evaluate import LIKERT, SurveyAnswer
from .render import write_mp4

KEY_VERSION = 1
"""The layout version written into every answer key."""

INSTRUCTIONS = """\
Each pair shows the same character making the same expression, animated two ways.
Watch option 1 and option 2 of a pair, then rate them in answers.csv:
  1 = option 1 is a lot better   4 = no difference   7 = option 2 is a lot better
Write one row per participant: a name or code, then one number per pair.
Leave a cell empty to skip a pair.
"""


def _pair_name(k: int, n: int) -> str:
    return f"pair_{k + 1:0{max(2, len(str(n)))}d}"


def export_pairs(
    clips: Mapping[tuple[str, str], Mapping[str, np.ndarray]],
    folder: str | os.PathLike,
    key_path: str | os.PathLike,
    *,
    fps: float = 24.0,
    seed: int = 0,
) -> list[Path]:
    """Write randomised pairs of clips for a blind comparison, and their answer key apart.

    Args:
        clips: ``clips[(character, expression)] = {method: frames}`` with exactly
            two methods per pair (the same two everywhere) and ``frames`` the
            ``(T, h, w, 3)`` uint8 renders.
        folder: the participants' folder; it must not exist yet or be empty.
            Gets ``pair_NN_option_1.mp4``, ``pair_NN_option_2.mp4``,
            ``answers.csv`` (the header to fill in) and ``instructions.txt``.
        key_path: where the answer key (JSON) goes; not inside ``folder``.
        fps: the clips' frame rate.
        seed: the order of the pairs and the side of each method follow from it.

    Returns:
        The paths written into ``folder``.
    """
    out, key_file = Path(folder).resolve(), Path(key_path).resolve()
    if out in key_file.parents:
        raise ValueError(
            f"export_pairs: the answer key {key_file} must be kept apart from the participants' "
            f"folder {out}; give a key_path outside it"
        )
    if out.exists() and any(out.iterdir()):
        raise ValueError(f"export_pairs: {out} is not empty; give a new or empty folder")
    if not clips:
        raise ValueError("export_pairs: no clips given")
    methods = {tuple(sorted(m)) for m in clips.values()}
    if len(methods) != 1 or len(next(iter(methods))) != 2:
        raise ValueError(
            f"export_pairs: every pair needs the same two methods, got {sorted(methods)}"
        )
    rng = np.random.default_rng(seed)
    order = [list(clips)[i] for i in rng.permutation(len(clips))]
    out.mkdir(parents=True, exist_ok=True)
    written, pairs = [], {}
    for k, (character, expression) in enumerate(order):
        name = _pair_name(k, len(order))
        shown = sorted(clips[(character, expression)])
        if rng.integers(2):
            shown.reverse()
        for side, method in enumerate(shown, start=1):
            path = out / f"{name}_option_{side}.mp4"
            written.append(write_mp4(clips[(character, expression)][method], path, fps=fps))
        pairs[name] = {
            "character": character,
            "expression": expression,
            "option_1": shown[0],
            "option_2": shown[1],
        }
    sheet = out / "answers.csv"
    with sheet.open("w", newline="") as f:
        csv.writer(f).writerow(["participant", *pairs])
    (out / "instructions.txt").write_text(INSTRUCTIONS)
    key_file.parent.mkdir(parents=True, exist_ok=True)
    key_file.write_text(
        json.dumps({"version": KEY_VERSION, "seed": seed, "pairs": pairs}, indent=1) + "\n"
    )
    return [*written, sheet, out / "instructions.txt"]


def read_key(key_path: str | os.PathLike) -> dict[str, dict[str, str]]:
    """The pairs of an answer key written by :func:`export_pairs`, ``{pair: {...}}``."""
    path = Path(key_path)
    try:
        record = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: not a readable answer key ({err})") from err
    if not isinstance(record, dict) or record.get("version") != KEY_VERSION:
        raise ValueError(f"{path}: not an answer key of version {KEY_VERSION}")
    pairs = record.get("pairs")
    fields = {"character", "expression", "option_1", "option_2"}
    if not isinstance(pairs, dict) or not all(
        isinstance(p, dict) and fields <= set(p) for p in pairs.values()
    ):
        raise ValueError(f"{path}: every pair needs the fields {sorted(fields)}")
    return pairs


def read_answers(
    answers_csv: str | os.PathLike, key_path: str | os.PathLike, *, rnn: str = "RNN"
) -> list[SurveyAnswer]:
    """Join a filled-in ``answers.csv`` with its key: one :class:`SurveyAnswer` per cell.

    ``rnn`` names the method whose side decides the orientation (7 = it is a
    lot better). Blank cells become ``answer=None``; anything else that is
    not an integer 1..7 is an error naming the file, line and pair.
    """
    path = Path(answers_csv)
    pairs = read_key(key_path)
    if any(rnn not in (p["option_1"], p["option_2"]) for p in pairs.values()):
        raise ValueError(f"{key_path}: method {rnn!r} is not in every pair of the key")
    with path.open(newline="", encoding="utf-8-sig") as f:  # -sig: spreadsheets often add a BOM
        rows = list(csv.reader(f))
    if not rows or not rows[0] or rows[0][0].strip() != "participant":
        raise ValueError(
            f"{path}, line 1: expected the header 'participant,pair_01,...' with commas "
            f"between cells, got {(rows[0] if rows else [])[:3]}"
        )
    header = [h.strip() for h in rows[0][1:]]
    unknown = [h for h in header if h not in pairs]
    if unknown:
        raise ValueError(f"{path}, line 1: pairs {unknown} are not in the key {key_path}")
    repeated = sorted({h for h in header if header.count(h) > 1})
    if repeated:
        raise ValueError(f"{path}, line 1: the columns {repeated} appear more than once")
    answers, seen = [], set()
    for line, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(rows[0]):
            raise ValueError(
                f"{path}, line {line}: {len(row)} cells, the header has {len(rows[0])}"
            )
        who = row[0].strip()
        if not who or who in seen:
            raise ValueError(f"{path}, line {line}: participant {who!r} is empty or repeated")
        seen.add(who)
        for pair, cell in zip(header, row[1:], strict=True):
            text = cell.strip()
            if text and not (text.isdigit() and int(text) in LIKERT):
                raise ValueError(
                    f"{path}, line {line}, {pair}: {text!r} is not an answer 1 to 7 (or blank)"
                )
            p = pairs[pair]
            answers.append(
                SurveyAnswer(
                    who, p["character"], p["expression"], int(text) if text else None,
                    rnn_first=p["option_1"] == rnn,
                )
            )  # fmt: skip
    if not answers:
        raise ValueError(f"{path}: no participant's answers below the header")
    return answers
