#!/usr/bin/env python3
"""How far a drive's odometer departs from the map's s: the number behind the
real-road odometer model (docs/SCIENCE.md "Real roads").

For each (drive log, track CSV) pair — the CSV from `terraloc track --log LOG
--csv CSV`, whose s_true_m is the drive's GNSS track projected on the map —
the log's speed_mps is integrated over all its rows and compared with s_true
at the scored rows. The speed error averaged over T seconds, (e(t+T) - e(t))/T,
has an RMS over every start time t; a Gauss-Markov speed error of std sigma
and correlation time tau has a T-second mean of variance
sigma^2 * 2/x^2 * (x - 1 + e^-x), x = T/tau, so each RMS gives the sigma such
a model needs (tau = 30 s, the tracker's odometer_corr_time_s on surveyed maps).
Prints the median and the range over the pairs.

  bench/odometer_error.py LOG1 CSV1 [LOG2 CSV2 ...]

Needs numpy (Debian: python3-numpy). Bounded: reads the files once.
"""
import csv
import sys

import numpy as np

TAU = 30.0
WINDOWS = (10, 30, 60, 120)


def speed_error_rms(log, track_csv):
    rows = list(csv.DictReader(open(log)))
    truth = {r["t_s"]: r for r in csv.DictReader(open(track_csv))}
    dist, prev, t_out, e_out, v_out, s0 = 0.0, None, [], [], [], None
    for r in rows:
        t, v = float(r["t_s"]), float(r["speed_mps"])
        if prev is not None:
            dist += 0.5 * (v + prev[1]) * (t - prev[0])
        prev = (t, v)
        q = truth.get(r["t_s"])
        if q is None or q["s_true_m"] == "nan":
            continue
        s = float(q["s_true_m"])
        if s0 is None:
            s0 = s - dist
        t_out.append(t)
        e_out.append(s0 + dist - s)
        v_out.append(v)
    t, e, v = map(np.array, (t_out, e_out, v_out))
    out = []
    for T in WINDOWS:
        e2 = np.interp(t + T, t, e)
        m = (t + T <= t[-1]) & (v > 5)
        out.append(np.sqrt(np.mean(((e2[m] - e[m]) / T) ** 2)))
    return out


def main():
    args = sys.argv[1:]
    if not args or len(args) % 2:
        sys.exit(__doc__)
    rms = np.array([speed_error_rms(log, trk) for log, trk in zip(args[::2], args[1::2])])
    print(f"odometer speed error against the map over {len(rms)} drives, mean over T "
          f"[m/s RMS] -> sigma of a {TAU:g} s Gauss-Markov error:")
    for i, T in enumerate(WINDOWS):
        x = T / TAU
        k = np.sqrt(2 / x ** 2 * (x - 1 + np.exp(-x)))
        col = rms[:, i]
        print(f"  T = {T:3d} s: RMS median {np.median(col):.4f} ({col.min():.4f}-{col.max():.4f}) "
              f"-> sigma median {np.median(col) / k:.4f} ({col.min() / k:.4f}-{col.max() / k:.4f})")


if __name__ == "__main__":
    main()
