"""Retrain records of the results store from scratch and compare them with what the store holds.

    python scripts/retrain.py                 # every record (as long as the book's first execution)
    python scripts/retrain.py --sample        # a sample: the cheapest record of each chapter (CI)
    python scripts/retrain.py --chapter rnn_steps

A record's key says everything its result depends on, so retraining it must
give the stored result again, up to the float32 rounding that differs
between machines (vector width, thread count, the compiled LSTM kernel or
torch's operations). For a cross-validation record the comparison is the
largest relative difference of a fold's total cost; for a network, that of
its cost on the held-out test sequences. Above ``--tolerance`` the record is
stale: some change to the code changed results without bumping
``retarget_lib.experiments.RESULTS_VERSION``. The command then exits with
status 1 and says to bump it and re-record (``bash scripts/execute.sh --record``).
Each row names the versions of numpy, scipy, torch and trimesh that differ
from those the record was made with (``=`` when none do), so that after a
refresh of requirements.lock the records whose numbers moved are named with
the packages that moved. ``--json FILE`` writes every comparison, for
measuring the spread.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from retarget_lib import experiments, provenance, store
from retarget_lib.rnn import RNNConfig

TOLERANCE = 0.02
"""The largest relative difference of a fold's cost that the check accepts: several times the
spread of retraining records as another machine would (``scripts/other_machine.py``:
another vector width, another thread count, torch's LSTM steps instead of the compiled
ones), where short runs come out bit for bit the same and long ones move a fold by a
fraction of a percent (``--json FILE`` writes every comparison, for measuring it)."""


def select(records: list[tuple[Path, dict]], sample: bool, chapter: str | None) -> list:
    """The records to retrain: all, one chapter's, or a sample.

    The sample is the cheapest cross-validation record of each chapter and
    the cheapest network record of all (a final network takes more than a
    minute to train; one of a few seconds covers the same code).
    """
    chosen = [(p, r) for p, r in records if chapter in (None, r["provenance"].get("chapter"))]
    if not sample:
        return chosen
    cheapest: dict[str, tuple[Path, dict]] = {}
    for path, record in chosen:
        made = record["provenance"]
        group = "network" if record["kind"] == "network" else made.get("chapter") or "-"
        if group not in cheapest or made["wall_s"] < cheapest[group][1]["provenance"]["wall_s"]:
            cheapest[group] = (path, record)
    return [cheapest[g] for g in sorted(cheapest)]


def retrain(record: dict, run: experiments.RunData) -> tuple[list[float], list[float]]:
    """The stored and the retrained values of ``record`` (fold totals, or the test cost)."""
    key, result = record["key"], record["result"]
    config = RNNConfig.from_dict(key["config"])
    common = {
        "profile_name": key["profile"]["name"], "scale": False, "seed": key["seed"],
        "use_cache": False, "run_data": run, "window": key["window"],
    }  # fmt: skip
    if record["kind"] == "network":
        final = experiments.final_retargeter(config, **common)
        return [result["test_cost"]], [final.test_cost]
    again = experiments.cross_validate(config, stratified=key["stratified"], **common)
    return [fold["total"] for fold in result["folds"]], again.fold_totals.tolist()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--sample", action="store_true", help="the cheapest record per chapter")
    parser.add_argument("--chapter", help="only the records this chapter made")
    parser.add_argument("--tolerance", type=float, default=TOLERANCE, help=f"({TOLERANCE})")
    parser.add_argument("--json", type=Path, help="write every comparison to this file")
    args = parser.parse_args(argv)
    readable, broken = [], []
    for path, record in store.records():
        (broken if isinstance(record, store.RecordError) else readable).append((path, record))
    for path, err in broken:
        print(f"FAIL {path}: {err}")
    run = experiments.book_data()
    print(f"retraining on {provenance.machine_line()}")
    print("| record | chapter | kind | configuration | stored | retrained | largest difference "
          "| packages since |\n|:--|:--|:--|:--|--:|--:|--:|:--|")  # fmt: skip
    rows, stale = [], []
    t0 = time.perf_counter()
    for path, record in select(readable, args.sample, args.chapter):
        key, chapter = record["key"], record["provenance"].get("chapter") or "-"
        config = experiments.describe(RNNConfig.from_dict(key["config"]))
        if key["data"] != run.fingerprint or key["results_version"] != experiments.RESULTS_VERSION:
            stale.append(f"{path}: recorded on data {key['data']} at results version "
                         f"{key['results_version']}; this code has {run.fingerprint} at "
                         f"{experiments.RESULTS_VERSION}: no chapter reads it")  # fmt: skip
            continue
        stored, again = retrain(record, run)
        worst = max(abs(a - s) / abs(s) for s, a in zip(stored, again, strict=True))
        rows.append({"record": path.stem, "chapter": chapter, "stored": stored, "again": again,
                     "difference": worst, "kind": record["kind"]})  # fmt: skip
        moved = provenance.package_changes(record["provenance"])
        print(f"| {path.stem[:12]} | {chapter} | {record['kind']} | {config} | "
              f"{sum(stored):,.1f} | {sum(again):,.1f} | {100 * worst:.3f} % | {moved or '='} |",
              flush=True)  # fmt: skip
        if worst > args.tolerance:
            since = f" Packages since it was recorded: {moved}." if moved else ""
            stale.append(
                f"{path}: stored {sum(stored):,.3f}, retrained {sum(again):,.3f}; a fold differs "
                f"by {100 * worst:.2f} % (tolerance {100 * args.tolerance:g} %).{since} If a "
                "change to the code or the lock was meant to change results, bump "
                "retarget_lib.experiments.RESULTS_VERSION and re-record the store "
                "(bash scripts/execute.sh --record)"
            )
    seconds = time.perf_counter() - t0
    if args.json:
        args.json.write_text(json.dumps({"machine": provenance.machine(), "rows": rows}, indent=1))
    largest = max((r["difference"] for r in rows), default=0.0)
    print(f"{len(rows)} records retrained in {seconds:.0f} s; largest difference "
          f"{100 * largest:.3f} %")  # fmt: skip
    for line in stale:
        print(f"FAIL {line}")
    return 1 if stale or broken else 0


if __name__ == "__main__":
    sys.exit(main())
