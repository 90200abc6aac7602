"""Delete cached RNN results, models and compiled kernels that the current code can never use again.

    python scripts/prune_cache.py            # delete them, and say how much was freed
    python scripts/prune_cache.py --dry-run  # only list them

The cache (``~/.cache/retarget_lib/experiments``, or ``RETARGET_CACHE``) keeps
every result under a key that includes a fingerprint of the code, so each
change to the runner's sources leaves the old results behind, unread. See
``retarget_lib.experiments.prune_cache`` for what goes; run it from the
checkout whose results you want to keep. Compiled LSTM kernels of other
sources, flags, compilers or CPUs go too (``retarget_lib.rnn.kernel.prune``).
"""

from __future__ import annotations

import argparse

from retarget_lib import experiments
from retarget_lib.rnn import kernel


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dry-run", action="store_true", help="list, do not delete")
    args = parser.parse_args()
    verb = "would free" if args.dry_run else "freed"
    for folder, sizes in (
        (experiments.cache_dir(), experiments.prune_cache(dry_run=args.dry_run)),
        (kernel.kernel_dir(), kernel.prune(dry_run=args.dry_run)),
    ):
        for path in sizes:
            print(path.name)
        print(f"{len(sizes)} files in {folder}: {verb} {sum(sizes.values()) / 1e6:.1f} MB")


if __name__ == "__main__":
    main()
