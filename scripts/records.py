"""List the records of the results store: what the book's RNN tables and networks rest on.

    python scripts/records.py                  # one line per record, then the store's size
    python scripts/records.py --chapter rnn_steps
    python scripts/records.py --store DIR      # another store (default: results/)

Each line gives the record's id, its kind, the chapter that recorded it, the
configuration (the settings that differ from section 5.3.1's, at the
profile's sizes), the profile, the machine it was trained on, the wall time,
and the total cost over the five folds (for a network: the cost of its
predictions on the held-out test sequences). A record that cannot be read is
listed with the reason, and the command then exits with status 1.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from retarget_lib import provenance, store
from retarget_lib.experiments import describe
from retarget_lib.rnn import RNNConfig


def summary(record: dict) -> list[str]:
    """A record's columns: id, kind, chapter, configuration, profile, machine, seconds, total."""
    key, result, made = record["key"], record["result"], record["provenance"]
    if record["kind"] == "cross-validation":
        total = sum(fold["total"] for fold in result["folds"])
        extra = [f"window {key['window']}"] + (["stratified"] if key["stratified"] else [])
    else:
        total, extra = result["test_cost"], ["test sequences"]
    return [
        record["kind"],
        made.get("chapter") or "-",
        "; ".join([describe(RNNConfig.from_dict(key["config"])), *extra]),
        key["profile"]["name"],
        provenance.machine_line(made["machine"]),
        f"{made['wall_s']:.0f} s",
        f"{total:,.0f}",
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--store", type=Path, help="the store's folder (default: results/)")
    parser.add_argument("--chapter", help="only the records this chapter made")
    args = parser.parse_args(argv)
    root = args.store or store.results_dir()
    if root is None or not (root / "records").is_dir():
        print(f"no results store at {root}", file=sys.stderr)
        return 1
    bad = 0
    for path, record in store.records(root):
        if isinstance(record, store.RecordError):
            print(f"{path.stem}  UNREADABLE: {record}")
            bad += 1
        elif args.chapter in (None, record["provenance"].get("chapter")):
            print("  ".join([path.stem[:12], *summary(record)]))
    files = [p for p in root.rglob("*") if p.is_file()]
    print(f"{len(files)} files, {sum(p.stat().st_size for p in files) / 1e6:.1f} MB in {root}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
