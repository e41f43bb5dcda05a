"""Summarise a py-spy profile of the rig loop: the share of samples per frame (docs/rig.md).

    py-spy record -r 100 -f raw -o prof.txt --subprocesses --nonblocking -- \\
        python benchmarks/bench_rig.py --ticks 3000
    python benchmarks/pyspy_summary.py prof.txt [--root FRAME] [--exclude FRAME] [--top 15]

For each process, the samples whose stack holds ``--root`` (default: the runner's loop,
``run_experiment``; rig-sim's is ``SimServer._session``), without those holding ``--exclude``
(default: ``warm_up``, before the clock starts): the inclusive share of each function and
the self share of each line, in percent of those samples. py-spy counts a thread that is
runnable but waiting for a CPU as busy, so on a loaded machine a share is wall time, not CPU.
"""

from __future__ import annotations

import argparse
import collections
import re


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("profile", help="py-spy raw (collapsed stacks) output")
    p.add_argument("--root", default="run_experiment (sea_multilink/rig/runner.py")
    p.add_argument("--exclude", default="warm_up (")
    p.add_argument("--top", type=int, default=15)
    args = p.parse_args()
    procs: dict[str, list[tuple[list[str], int]]] = collections.defaultdict(list)
    with open(args.profile) as f:
        for line in f:
            stack, _, count = line.rstrip("\n").rpartition(" ")
            frames = stack.split(";")
            procs[frames[0]].append((frames[1:], int(count)))
    for proc, rows in procs.items():
        chosen = []
        for frames, c in rows:
            at = [i for i, fr in enumerate(frames) if args.root in fr]
            if at and not (args.exclude and any(args.exclude in fr for fr in frames)):
                chosen.append((frames[at[0] :], c))
        total = sum(c for _, c in chosen)
        if not total:
            continue
        inclusive: collections.Counter[str] = collections.Counter()
        own: collections.Counter[str] = collections.Counter()
        for frames, c in chosen:
            for fn in {re.sub(r":\d+\)", ")", fr) for fr in frames}:
                inclusive[fn] += c
            own[frames[-1]] += c
        print(f"{proc[:90]}: {total} samples under {args.root!r}")
        print("  inclusive, per function:")
        for fn, c in inclusive.most_common(args.top):
            print(f"  {100 * c / total:6.1f} %  {fn}")
        print("  self, per line:")
        for fn, c in own.most_common(args.top):
            print(f"  {100 * c / total:6.1f} %  {fn}")


if __name__ == "__main__":
    main()
