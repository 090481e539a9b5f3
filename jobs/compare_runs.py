#!/usr/bin/env python3
"""Compares the last common step of two sph output folders (datasets ordered by id):
prints the largest difference per field; exit 1 when they are not bitwise equal.
Usage: compare_runs.py OUT_A OUT_B   (needs h5py)"""
import glob
import os
import sys

import h5py
import numpy as np


def steps(d):
    return {os.path.basename(f): f for f in glob.glob(os.path.join(d, "step_*.h5"))}


a, b = steps(sys.argv[1]), steps(sys.argv[2])
common = sorted(set(a) & set(b))
if not common:
    sys.exit("no common step files")
last = common[-1]
equal = True
with h5py.File(a[last], "r") as fa, h5py.File(b[last], "r") as fb:
    for name in ("position", "velocity", "density", "pressure", "id"):
        if name not in fa or name not in fb:
            continue
        x, y = np.asarray(fa[name]), np.asarray(fb[name])
        if x.shape != y.shape:
            print(f"{last} {name}: shapes differ {x.shape} vs {y.shape}")
            equal = False
            continue
        d = float(np.max(np.abs(x.astype(np.float64) - y))) if x.size else 0.0
        same = bool(np.array_equal(x, y))
        equal &= same
        print(f"{last} {name}: max |diff| = {d:.3g} ({'bitwise equal' if same else 'differs'})")
sys.exit(0 if equal else 1)
