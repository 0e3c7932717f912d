#!/usr/bin/env python3
"""The floor under any mesh writer: the time to write N bytes into a new file with write(2)
in 4 MiB chunks, as sdfkit's writers do (a temporary file, then rename), nothing formatted.
Usage: scripts/bench-rawwrite.py DIR SIZE_BYTES... (RUNS=5): median seconds per size.
DIR should be the folder the writer benchmark writes into (a tmpfs: mktemp -d -p /dev/shm)."""
import os, statistics, sys, time

runs = int(os.environ.get("RUNS", "5"))
folder = sys.argv[1]
chunk = b"\x01" * (4 << 20)
for size in map(int, sys.argv[2:]):
    times = []
    for r in range(runs + 1):  # the first run touches fresh pages; it is not counted
        tmp, final = os.path.join(folder, "raw.tmp"), os.path.join(folder, "raw.bin")
        t = time.perf_counter()
        fd = os.open(tmp, os.O_CREAT | os.O_WRONLY | os.O_TRUNC, 0o644)
        left = size
        while left > 0:
            left -= os.write(fd, chunk[: min(left, len(chunk))])
        os.close(fd)
        os.replace(tmp, final)
        if r:
            times.append(time.perf_counter() - t)
    os.remove(final)
    print(f"{size} bytes ({size / 1e6:.1f} MB): {statistics.median(times):.4f} s median of {runs}")
