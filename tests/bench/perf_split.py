"""Where a raftbox run's CPU went, from perf: Box2D's, raftbox's own step work, frames, the rest.

    perf record -F 499 --call-graph dwarf,16384 -o run.data ./raftbox ... --threads 1
    python tests/bench/perf_split.py run.data

A sample with b2World_Step below rb_box2d_step on its stack is Box2D's; any other under
rb_box2d_step is raftbox's own work (the time split's "model forces, cells and wake rules"),
given to the function nearest below the step (raftbox's, or Box2D's API that raftbox calls:
b2Body_*); a sample in a frame's write is the frames'. perf's cpu-clock samples are on-CPU
time, so unlike the time split's wall clock they do not stretch with the machine's load.
(docs/performance.md, "raftbox's own share of the step".)
"""
from __future__ import annotations

import collections
import subprocess
import sys


def stacks(data: str):
    """Each sample's function names, innermost first."""
    out = subprocess.run(["perf", "script", "-i", data, "-F", "ip,sym", "--no-inline"], capture_output=True,
                         text=True, check=True).stdout
    for sample in out.split("\n\n"):
        names = []
        for line in sample.strip().splitlines():
            fields = line.strip().split(None, 1)
            names.append(fields[1].split("+")[0] if len(fields) > 1 else "?")
        if names:
            yield names


def main() -> None:
    total = 0
    parts: collections.Counter[str] = collections.Counter()
    own: collections.Counter[str] = collections.Counter()
    for names in stacks(sys.argv[1]):
        total += 1
        if "rb_box2d_step" in names:
            below = names[:names.index("rb_box2d_step")]
            if "b2World_Step" in below:
                parts["Box2D (b2World_Step)"] += 1
                continue
            parts["raftbox's own step work"] += 1
            # The callee of the step: the outermost function below it, past the task pool.
            callee = next((f for f in reversed(below) if not f.startswith("rb_tasks")), "rb_box2d_step (itself)")
            own[callee] += 1
        elif "rb_run_write_frame" in names or "rb_output_write_frame" in names:
            parts["frames"] += 1
        else:
            parts["the rest (set-up, the run loop)"] += 1
    print(f"{total} samples")
    for name, count in parts.most_common():
        print(f"  {name:32s} {count:7d} {100 * count / total:6.2f}%")
    box2d, mine = parts["Box2D (b2World_Step)"], parts["raftbox's own step work"]
    print(f"raftbox's own / Box2D: {mine / max(box2d, 1):.3f}; its parts:")
    for name, count in own.most_common(12):
        print(f"  {name:40s} {count:6d} {100 * count / total:6.2f}% of the run, {100 * count / max(mine, 1):5.1f}% of own")


if __name__ == "__main__":
    main()
