"""Missing points against kept measured points of each repaired region, from refine logs.

Usage: ``python benchmarks/gap_shares.py WORK`` with ``WORK`` the ``--work`` folder of a
``bench_generalization.py --keep`` run. ``refine`` logs a region whose measured points were
kept and whose missing points were filled as two entries side by side, ``K points corrupt ->
kept`` and ``M points missing -> FILL``, with the same held-out errors. M / K is the share
that ``intrashape.repair.repair_samples(hole_share=...)`` compares: a gap (its kept measured
points are its flanks) lies above ``hole_share``, a corruption with holes that was kept as
measured at or below it. Prints the smallest and largest shares and how many there are.
"""

import argparse
import re
from itertools import pairwise
from pathlib import Path

ENTRY = re.compile(r"(\d+) points (corrupt|missing) -> (\w+) \(held-out errors ([^)]*)\)")
SAMPLE = re.compile(r"sample (\S+): \d+ damaged region\(s\): (.*)")


def shares(work: Path) -> list[tuple[float, str, str, int, int]]:
    """(missing / kept, group, sample, missing, kept) of every kept-and-filled region."""
    found = []
    for log in sorted(work.glob("*/results/logs/refine/*.log")):
        group = log.parents[3].name
        for line in log.read_text().splitlines():
            m = SAMPLE.search(line)
            if not m:
                continue
            entries = ENTRY.findall(m.group(2))
            for (kept, kind, fill, err), (lost, kind2, _, err2) in pairwise(entries):
                if (kind, fill, kind2) == ("corrupt", "kept", "missing") and err and err == err2:
                    share = int(lost) / int(kept)
                    found.append((share, group, m.group(1), int(lost), int(kept)))
    return sorted(found)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("work", type=Path, help="a bench_generalization.py --work folder")
    parser.add_argument("--hole-share", type=float, default=0.1)
    args = parser.parse_args(argv)
    rows = shares(args.work)
    for name, part in (
        ("corruptions with holes", [r for r in rows if r[0] <= args.hole_share]),
        ("gaps with kept flanks", [r for r in rows if r[0] > args.hole_share]),
    ):
        print(f"{name}: {len(part)}")
        for share, group, sample, lost, kept in part[:3] + part[3:][-3:]:
            print(f"  {share:.3f}  {group} {sample}: {lost} missing / {kept} kept")


if __name__ == "__main__":
    main()
