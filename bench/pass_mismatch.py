#!/usr/bin/env python3
"""How two passes of one road differ: the numbers behind docs/SCIENCE.md "Real roads".

For a map pass and a drive pass of the shared I-376 data (rtk_fixed rows), the
drive's points are projected onto the map pass's centreline (points within 3 m);
it prints the pitch mismatch at the same place (RMS, mean), its RMS left after
removing box means of 5 m … 3 km (how much of it is short-wave), its
autocorrelation by lag, the cost of shifting the drive along the map in 2 km
windows (raw and with a 50 m high-pass), and how the odometer (speed_mps
integrated) compares with the map's s.

  bench/pass_mismatch.py MAP_PASS DRIVE_PASS [DATA_DIR]
  e.g. bench/pass_mismatch.py i376_2024-07-11-13-15-43 i376_2024-07-11-13-48-30

Needs numpy (Debian: python3-numpy). Bounded: one pass pair, a few seconds.
"""
import os
import sys

import numpy as np

R_EARTH = 6378137.0


def load(data, name):
    return np.genfromtxt(os.path.join(data, name + ".csv"), delimiter=",", names=True)


def enu(a, lat0, lon0):
    return np.c_[np.radians(a["lon_deg"] - lon0) * R_EARTH * np.cos(np.radians(lat0)),
                 np.radians(a["lat_deg"] - lat0) * R_EARTH]


def project(poly, s_poly, q):
    """(lateral distance, s) of q on the polyline, nearest vertex's two pieces."""
    k = int(np.argmin(np.hypot(*(poly - q).T)))
    best = (np.inf, 0.0)
    for m in (k - 1, k):
        if m < 0 or m + 1 >= len(poly):
            continue
        a, b = poly[m], poly[m + 1]
        ab = b - a
        length = np.hypot(*ab)
        if length == 0:
            continue
        t = np.clip(np.dot(q - a, ab) / length ** 2, 0, 1)
        d = np.hypot(*(q - (a + t * ab)))
        if d < best[0]:
            best = (d, s_poly[m] + t * length)
    return best


def box(x, n):
    return np.convolve(x, np.ones(n) / n, mode="same") if n > 1 else x


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    data = sys.argv[3] if len(sys.argv) > 3 else os.path.join(root, "..", "shared", "data", "i376-parkway")
    if not os.path.isdir(data):
        sys.exit(f"pass_mismatch: no data at {data} (the shared I-376 passes)")
    A = load(data, sys.argv[1])
    lat0, lon0 = A["lat_deg"][0], A["lon_deg"][0]
    A = A[A["rtk_fixed"] == 1]
    pa = enu(A, lat0, lon0)
    s = np.r_[0, np.cumsum(np.hypot(*np.diff(pa, axis=0).T))]
    keep = np.r_[True, np.diff(s) > 0.3]
    pa, s, pm = pa[keep], s[keep], A["pitch_deg"][keep]
    B_all = load(data, sys.argv[2])
    fixed = B_all["rtk_fixed"] == 1
    B = B_all[fixed]
    pb = enu(B, lat0, lon0)
    tr = np.array([project(pa, s, q) for q in pb])
    lat, sb = tr[:, 0], tr[:, 1]
    ok = (lat < 3) & (sb > 1) & (sb < s[-1] - 1)
    e = B["pitch_deg"] - np.interp(sb, s, pm)
    print(f"map {sys.argv[1]} ({s[-1]:.0f} m), drive {sys.argv[2]}: {ok.sum()} points within 3 m, "
          f"median lateral {np.median(lat[ok]):.2f} m")
    print(f"pitch mismatch: RMS {np.sqrt(np.mean(e[ok] ** 2)):.3f} deg, mean {e[ok].mean():+.3f} deg")
    order = np.argsort(sb[ok])
    ss, ee = sb[ok][order], e[ok][order]
    g = np.arange(ss[0], ss[-1], 2.5)
    eg = np.interp(g, ss, ee)
    print("RMS left after removing a box mean of L (the part shorter than L):")
    for L in (5, 10, 20, 50, 100, 200, 500, 1000, 3000):
        print(f"  L = {L:5d} m: {np.sqrt(np.mean((eg - box(eg, int(L / 2.5))) ** 2)):.3f} deg")
    x = eg - eg.mean()
    acf = np.correlate(x, x, "full")[len(x) - 1:]
    acf /= acf[0]
    print("autocorrelation: " + ", ".join(f"{L:g} m {acf[int(L / 2.5)]:.2f}" for L in
                                          (2.5, 5, 10, 25, 50, 100, 200, 400, 800)))
    # Cost of a shift in 2 km windows: RMS of the (mean-removed) residual.
    shifts = (-30, -20, -10, -5, -2, 0, 2, 5, 10, 20, 30)
    mg = np.interp(np.arange(0, s[-1], 0.5), s, pm)
    zg = np.interp(np.arange(0, s[-1], 0.5), ss, B["pitch_deg"][ok][order])
    hp = lambda v: v - box(v, 100)  # 50 m high-pass on the 0.5 m grid
    print("shift cost in 2 km windows, RMS of the residual [deg] at shifts " + " ".join(map(str, shifts)) + " m:")
    for lo in range(1000, int(s[-1]) - 2000, 2000):
        w = slice(int(lo / 0.5), int((lo + 2000) / 0.5))
        raw = [np.std(zg[w] - np.roll(mg, -int(d / 0.5))[w]) for d in shifts]
        high = [np.std(hp(zg)[w] - np.roll(hp(mg), -int(d / 0.5))[w]) for d in shifts]
        print(f"  {lo:5d}-{lo + 2000:5d} m raw  " + " ".join(f"{c:.3f}" for c in raw))
        print(f"  {'':11s} high " + " ".join(f"{c:.3f}" for c in high))
    # The odometer: speed_mps integrated over all rows, against s on the map.
    t, v = B_all["t_s"], B_all["speed_mps"]
    odo = np.r_[0, np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))][fixed]
    i0, i1 = np.argmax(ok), len(ok) - 1 - np.argmax(ok[::-1])
    print(f"odometer over {sb[i1] - sb[i0]:.0f} m of map: {(odo[i1] - odo[i0]) - (sb[i1] - sb[i0]):+.1f} m "
          f"({((odo[i1] - odo[i0]) / (sb[i1] - sb[i0]) - 1) * 100:+.3f} %)")


if __name__ == "__main__":
    main()
