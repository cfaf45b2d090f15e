"""XDMF time series, inline XML against HDF5: write time, file sizes, and the time and memory for
meshio to read one step, for series of SNAPSHOTSxPOINTS (synthetic deflections, a straight arm).

    python benchmarks/bench_xdmf.py [--sizes 101x33,1001x65,1001x257,10001x257] [--dir DIR]

The read is in a fresh interpreter: its wall time for TimeSeriesReader, read_points_cells and
read_data of the middle step, and the growth of its peak resident memory over the imports' (Linux).
The figures behind flexarm.fem.xdmf.HDF_ABOVE.
"""

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from flexarm.arm import Snapshots
from flexarm.fem import xdmf

READ = """
import sys, time
import h5py, meshio, numpy

def peak():   # MB; VmHWM starts afresh at exec, unlike ru_maxrss (Linux)
    return next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM")) / 1024

before = peak()
start = time.perf_counter()
with meshio.xdmf.TimeSeriesReader(sys.argv[1]) as reader:
    reader.read_points_cells()
    t, data, _ = reader.read_data(reader.num_steps // 2)
seconds = time.perf_counter() - start
print(seconds, peak() - before)
"""


def series(k, n):
    """Snapshots of k times and n points: a 2 m arm swinging and vibrating."""
    t, x = np.linspace(0, 10, k), np.linspace(0, 2, n)
    shape = (x / 2) ** 2
    v, w = 0.1 * np.sin(3 * t)[:, None] * shape, 0.05 * np.cos(5 * t)[:, None] * shape
    return Snapshots(t, x, v, w, 0.3 * t, 0.1 * np.sin(t))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="101x33,1001x65,1001x257,10001x257")
    p.add_argument("--dir", help="where to write the files (default: a temporary folder)")
    args = p.parse_args()
    print(f"{'snapshots x points':>20s} {'format':6s} {'write':>7s} {'xdmf MB':>8s} {'h5 MB':>7s} "
          f"{'read 1 step':>11s} {'peak MB':>8s}")
    with tempfile.TemporaryDirectory(dir=args.dir) as folder:
        for size in args.sizes.split(","):
            k, n = map(int, size.split("x"))
            snaps = series(k, n)
            for fmt in ("XML", "HDF"):
                path = Path(folder) / f"arm-{k}x{n}-{fmt}.xdmf"
                start = time.perf_counter()
                xdmf.write_xdmf(snaps, path, fmt)
                write = time.perf_counter() - start
                h5 = xdmf.h5_path(path)
                h5_mb = h5.stat().st_size / 1e6 if fmt == "HDF" else 0.0
                out = subprocess.run([sys.executable, "-c", READ, str(path)], capture_output=True, text=True,
                                     check=True).stdout.split()
                print(f"{f'{k} x {n} = {k * n:.2g}':>20s} {fmt:6s} {write:6.2f}s {path.stat().st_size / 1e6:8.2f} "
                      f"{h5_mb:7.2f} {float(out[0]):10.2f}s {float(out[1]):8.0f}")
                path.unlink()
                h5.unlink(missing_ok=True)


if __name__ == "__main__":
    main()
