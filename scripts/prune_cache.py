"""Delete cached RNN results and models that the current code can never read again.

    python scripts/prune_cache.py            # delete them, and say how much was freed
    python scripts/prune_cache.py --dry-run  # only list them

The cache (``~/.cache/retarget_lib/experiments``, or ``RETARGET_CACHE``) keeps
every result under a key that includes a fingerprint of the code, so each
change to the runner's sources leaves the old results behind, unread. See
``retarget_lib.experiments.prune_cache`` for what goes; run it from the
checkout whose results you want to keep.
"""

from __future__ import annotations

import argparse

from retarget_lib import experiments


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dry-run", action="store_true", help="list, do not delete")
    args = parser.parse_args()
    sizes = experiments.prune_cache(dry_run=args.dry_run)
    for path in sizes:
        print(path.name)
    verb = "would free" if args.dry_run else "freed"
    print(
        f"{len(sizes)} files in {experiments.cache_dir()}: {verb} {sum(sizes.values()) / 1e6:.1f} MB"
    )


if __name__ == "__main__":
    main()
