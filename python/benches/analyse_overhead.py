"""What crossing into Python costs per `Design.analyse` call: the median time of the call
against the same analysis with nothing converted (`_analyse_unconverted`), interleaved.

    python python/benches/analyse_overhead.py [--rounds 15] [--samples 360]

Run from the repository root after `pip install ./python`. A benchmark, not a test: the
machine's load moves the figures, so it prints medians and their ratio from one run.
"""

import argparse
import statistics
import time

import exosynth
from exosynth import _native

parser = argparse.ArgumentParser()
parser.add_argument("--rounds", type=int, default=15)
parser.add_argument("--samples", type=int, default=360)
parser.add_argument("--design", default="results/leg-synthesis/design-1.toml")
args = parser.parse_args()

design = exosynth.load_design(args.design)
full, bare, noop = [], [], []
for _ in range(args.rounds):
    t = time.perf_counter()
    design.analyse(samples=args.samples)
    full.append(time.perf_counter() - t)
    t = time.perf_counter()
    _native._analyse_unconverted(design, args.samples)
    bare.append(time.perf_counter() - t)
    t = time.perf_counter()
    design.name
    noop.append(time.perf_counter() - t)

f, b, n = (statistics.median(x) for x in (full, bare, noop))
print(f"design: {args.design}, samples {args.samples}, {args.rounds} rounds (medians)")
print(f"Design.analyse from Python      {f * 1e3:9.3f} ms")
print(f"the same analysis, unconverted  {b * 1e3:9.3f} ms")
print(f"conversion to numpy and dicts   {(f - b) * 1e3:9.3f} ms ({(f - b) / f * 100:.1f} % of the call)")
print(f"one attribute read (the floor)  {n * 1e6:9.3f} us")
