"""Turn a trajectory into a noisy "measurement": a CSV with time in seconds.

    python observe.py m4.nc --shear-rate 2.0 --noise-deg 1.0 --out m4.csv

Columns: time (s), inclination_angle (rad, with Gaussian noise), deformation.
"""

from __future__ import annotations

import argparse

import numpy as np

from mcvesicle.io import read_trajectory

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("trajectory")
parser.add_argument("--shear-rate", type=float, required=True, help="1/s")
parser.add_argument("--noise-deg", type=float, default=1.0)
parser.add_argument("--seed", type=int, default=0)
parser.add_argument("--out", required=True)
args = parser.parse_args()

ds = read_trajectory(args.trajectory)
rng = np.random.default_rng(args.seed)
angle = ds["inclination_angle"].values + rng.normal(0, np.radians(args.noise_deg), ds.sizes["time"])
with open(args.out, "w") as fh:
    fh.write("time,inclination_angle,deformation\n")
    for t, a, d in zip(ds["time"].values / args.shear_rate, angle, ds["deformation"].values,
                       strict=True):
        fh.write(f"{t:.6f},{a:.6f},{d:.6f}\n")
