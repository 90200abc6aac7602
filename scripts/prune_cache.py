"""Delete what the local cache holds that the current code never reads and nobody used lately.

    python scripts/prune_cache.py                 # delete it, and say how much was freed
    python scripts/prune_cache.py --dry-run       # only list it
    python scripts/prune_cache.py --keep-days 0   # also what another checkout used recently

The local cache (``~/.cache/retarget_lib``, or ``RETARGET_CACHE``) keeps what
a store miss trained, the synthetic session, the cleaned corpus and the
compiled LSTM kernels. An entry goes when this checkout's code would never
read it (another results version, other data code, another generator, a
kernel of another source or CPU) *and* it was not used for ``--keep-days``
days, so a checkout of another commit that shares the cache keeps its
files. See ``retarget_lib.experiments.prune_cache``. The results store in the
repository (``results/``) is never touched.
"""

from __future__ import annotations

import argparse

from retarget_lib import cache, experiments


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--dry-run", action="store_true", help="list, do not delete")
    parser.add_argument(
        "--keep-days", type=float, default=14.0, help="keep what was used this recently (14)"
    )
    args = parser.parse_args()
    sizes = experiments.prune_cache(keep_days=args.keep_days, dry_run=args.dry_run)
    for path in sizes:
        print(path.relative_to(cache.cache_dir()))
    verb = "would free" if args.dry_run else "freed"
    print(f"{len(sizes)} entries in {cache.cache_dir()}: {verb} {sum(sizes.values()) / 1e6:.1f} MB")


if __name__ == "__main__":
    main()
