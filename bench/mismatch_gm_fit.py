#!/usr/bin/env python3
"""Two-part Gauss–Markov fit of the pitch mismatch between two passes of one road.

The numbers behind PerturbOptions::surveyed_highway() (common/map/synth_profile.hpp).
For each MAP:DRIVE pair of the shared I-376 passes (rtk_fixed rows), the drive is
projected onto the map pass exactly as bench/pass_mismatch.py does, the mismatch
e(s) is put on a 2.5 m grid, and its autocorrelation (mean removed) is fitted by

    rho(tau) = w exp(-tau / L_short) + (1 - w) exp(-tau / L_long)

two ways (least squares; grid search over the two lengths, w linear; the
parts' stds split the RMS: short = sqrt(w) RMS, long = sqrt(1-w) RMS):
  acf:       the autocorrelation (mean removed) over lags 2.5 m .. 1 km;
  variogram: gamma(tau) = E[(e(s+tau) - e(s))^2] / 2 = RMS^2 (1 - rho(tau)) over
             lags 2.5 m .. 3 km. No mean is removed, so the long part is not cut
             by the record's own mean (a 12 km record holds only ~10 long
             correlation lengths: the acf's long length comes out short).

  bench/mismatch_gm_fit.py MAP:DRIVE [MAP:DRIVE ...] [--data DIR]
  e.g. bench/mismatch_gm_fit.py 13-15-43:13-48-30 11-53-20:12-26-03
  (short names are completed to i376_2024-07-11-HH-MM-SS)

Needs numpy (Debian: python3-numpy). Bounded: a few seconds per pair.
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pass_mismatch as pm  # noqa: E402


def mismatch_grid(data, map_name, drive_name):
    A = pm.load(data, map_name)
    lat0, lon0 = A["lat_deg"][0], A["lon_deg"][0]
    A = A[A["rtk_fixed"] == 1]
    pa = pm.enu(A, lat0, lon0)
    s = np.r_[0, np.cumsum(np.hypot(*np.diff(pa, axis=0).T))]
    keep = np.r_[True, np.diff(s) > 0.3]
    pa, s, pmap = pa[keep], s[keep], A["pitch_deg"][keep]
    B = pm.load(data, drive_name)
    B = B[B["rtk_fixed"] == 1]
    pb = pm.enu(B, lat0, lon0)
    tr = np.array([pm.project(pa, s, q) for q in pb])
    lat, sb = tr[:, 0], tr[:, 1]
    ok = (lat < 3) & (sb > 1) & (sb < s[-1] - 1)
    e = B["pitch_deg"] - np.interp(sb, s, pmap)
    order = np.argsort(sb[ok])
    ss, ee = sb[ok][order], e[ok][order]
    g = np.arange(ss[0], ss[-1], 2.5)
    return np.interp(g, ss, ee), np.sqrt(np.mean(e[ok] ** 2))


def acf_of(eg):
    x = eg - eg.mean()
    acf = np.correlate(x, x, "full")[len(x) - 1:]
    return acf / acf[0]


def rho_from_variogram(eg, rms, lags_k):
    return np.array([1 - np.mean((eg[k:] - eg[:-k]) ** 2) / (2 * rms ** 2) for k in lags_k])


def fit(eg, rms, use_variogram, h=2.5):
    max_lag_m = 3000.0 if use_variogram else 1000.0
    lags_k = np.unique(np.round(np.geomspace(1, max_lag_m / h, 60)).astype(int))
    lags = lags_k * h
    acf = acf_of(eg)
    r = rho_from_variogram(eg, rms, lags_k) if use_variogram else acf[lags_k]
    best = (np.inf, 0, 0, 0)
    for ls in np.arange(5.0, 200.0, 1.0):
        es = np.exp(-lags / ls)
        for ll in np.arange(200.0, 8000.0, 25.0):
            el = np.exp(-lags / ll)
            d = es - el
            w = np.clip(np.dot(r - el, d) / np.dot(d, d), 0, 1)
            c = np.sum((w * es + (1 - w) * el - r) ** 2)
            if c < best[0]:
                best = (c, w, ls, ll)
    _, w, ls, ll = best
    return np.sqrt(w) * rms, ls, np.sqrt(1 - w) * rms, ll, acf


def main():
    args = sys.argv[1:]
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    data = os.path.join(root, "..", "shared", "data", "i376-parkway")
    if "--data" in args:
        i = args.index("--data")
        data = args[i + 1]
        del args[i:i + 2]
    if not args:
        sys.exit(__doc__)
    full = lambda n: n if n.startswith("i376") else "i376_2024-07-11-" + n
    print("pair                 RMS    fit        short std / L    long std / L    acf 2.5/25/50/100/200/400 m")
    for pair in args:
        m, d = (full(p) for p in pair.split(":"))
        eg, rms = mismatch_grid(data, m, d)
        for vg in (False, True):
            ss, ls, sl, ll, acf = fit(eg, rms, vg)
            a = " ".join(f"{acf[int(L / 2.5)]:.2f}" for L in (2.5, 25, 50, 100, 200, 400))
            print(f"{pair:<20} {rms:.3f}  {'variogram' if vg else 'acf':<9}  {ss:.3f}° {ls:4.0f} m    "
                  f"{sl:.3f}° {ll:5.0f} m    {a if not vg else ''}")


if __name__ == "__main__":
    main()
