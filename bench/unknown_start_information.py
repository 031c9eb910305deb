#!/usr/bin/env python3
"""How far must a vehicle drive before the road itself says where it is?

The information limit of the unknown start on the shared I-376 passes,
independent of any tracker or search heuristic. For each MAP:DRIVE pair of
same-direction passes (rtk_fixed rows), the drive's 5 m block means of
attitude are placed at their TRUE positions on the map pass (the drive's own
GNSS track projected onto it: a perfect odometer, no scale error) and the
whole window is shifted by every candidate offset c along the road (2 m
steps). Each shift is scored by the exact Gaussian χ² of the residual under
the mismatch model the project stores in a single-pass map
(SurveyOptions::single_pass_mismatch: offset 0.2° over 300 m + 0.25° over
50 m, 0.05° per block) plus a diffuse constant (the window's mean removed),
the same statistic as common/track/global_matcher.cpp. The truth is c = 0.

For driven distances D (the window is the newest min(D, 2 km)) it prints
whether the truth is the best candidate at all, and by how much it beats the
best other mode (a local minimum over ±50 m, more than 100 m away). A
matcher cannot fix right before the truth is the best candidate; this is an
upper bound on what any statistic of these channels can do with this model.

--roll adds the roll channel as an independent second χ²: the passes' roll
differs by 0.7–1.2° RMS at the same place (lane changes, measured by this
script's --stats), modelled as 0.3° over 300 m + 0.8° over 40 m, 0.15° per
block.

  bench/unknown_start_information.py [--data DIR] [--roll] [--stats] [--pitch-model ...]
                                     [--json OUT] [MAP:DRIVE ...]
  (no pairs: all 14 ordered same-direction pairs; short names HH-MM-SS)

Needs numpy and scipy (Debian: python3-numpy python3-scipy). Bounded: ~10 s
per pair.
"""
import argparse
import itertools
import json
import os
import sys

import numpy as np
from scipy.ndimage import minimum_filter1d

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pass_mismatch as pm  # noqa: E402

EAST = ["12-04-46", "12-41-42", "13-15-43", "13-48-30"]
WEST = ["11-53-20", "12-26-03"]
PREFIX = "i376_2024-07-11-"
BLOCK_M = 5.0
WINDOW_M = 2000.0
STEP_M = 2.0
# (offset std, offset length, rest std, rest length, per-block noise)
MODELS = {"pitch_deg": (0.2, 300.0, 0.25, 50.0, 0.05), "roll_deg": (0.3, 300.0, 0.8, 40.0, 0.15)}
DISTANCES = [500, 1000, 1500, 2000, 2500, 3000, 3500, 4000, 5000, 6000]


def prepare(data, map_name, drive_name):
    A = pm.load(data, PREFIX + map_name)
    lat0, lon0 = A["lat_deg"][0], A["lon_deg"][0]
    A = A[A["rtk_fixed"] == 1]
    pa = pm.enu(A, lat0, lon0)
    s = np.r_[0, np.cumsum(np.hypot(*np.diff(pa, axis=0).T))]
    keep = np.r_[True, np.diff(s) > 0.3]
    pa, s, A = pa[keep], s[keep], A[keep]
    grid = np.arange(0.0, s[-1], 1.0)
    road = {ch: np.interp(grid, s, A[ch]) for ch in MODELS}
    B = pm.load(data, PREFIX + drive_name)
    t, v = B["t_s"], B["speed_mps"]
    odo = np.r_[0, np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))]
    f = B["rtk_fixed"] == 1
    tr = np.array([pm.project(pa, s, q) for q in pm.enu(B[f], lat0, lon0)])
    ok = tr[:, 0] < 3.0
    idx = (odo[f][ok] // BLOCK_M).astype(int)
    nb = int(odo[-1] // BLOCK_M)
    cnt = np.bincount(idx, minlength=nb + 1)[:nb]
    pos = np.bincount(idx, tr[ok, 1], minlength=nb + 1)[:nb] / np.maximum(cnt, 1)
    blocks = {ch: np.where(cnt > 0, np.bincount(idx, B[ch][f][ok], minlength=nb + 1)[:nb] / np.maximum(cnt, 1), np.nan)
              for ch in MODELS}
    return grid, road, pos, blocks, cnt


def chi2_curve(grid, road, pos, blocks, cnt, k_end, chans):
    n = min(k_end, int(WINDOW_M / BLOCK_M))
    ok = cnt[k_end - n:k_end] > 0
    if ok.sum() < 2:
        return None, None, int(ok.sum())
    p = pos[k_end - n:k_end][ok]
    cs = np.arange(-p.min(), grid[-1] - p.max(), STEP_M)
    chi = np.zeros(len(cs))
    d = np.abs(np.subtract.outer(p, p))
    for ch in chans:
        o_s, o_l, w_s, w_l, n_s = MODELS[ch]
        C = o_s ** 2 * np.exp(-d / o_l) + w_s ** 2 * np.exp(-d / w_l) + n_s ** 2 * np.eye(len(p)) + 100.0
        r = blocks[ch][k_end - n:k_end][ok][:, None] - np.interp(p[:, None] + cs[None, :], grid, road[ch])
        chi += np.sum(r * np.linalg.solve(C, r), axis=0)
    return cs, chi, int(ok.sum())


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("pairs", nargs="*", help="MAP:DRIVE (HH-MM-SS:HH-MM-SS); default all 14")
    ap.add_argument("--data", default=os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                   "../../shared/data/i376-parkway"))
    ap.add_argument("--roll", action="store_true", help="also score pitch + roll")
    ap.add_argument("--stats", action="store_true", help="print each pair's pitch/roll mismatch RMS")
    ap.add_argument("--pitch-model", help="OFFSET_STD,OFFSET_L,REST_STD,REST_L,NOISE (deg, m) instead of the stored default")
    ap.add_argument("--json", help="write the rows here")
    a = ap.parse_args()
    if a.pitch_model:
        v = [float(x) for x in a.pitch_model.split(",")]
        if len(v) != 5 or min(v) < 0 or v[1] <= 0 or v[3] <= 0:
            sys.exit("unknown_start_information: --pitch-model needs 5 numbers ≥ 0 (lengths > 0)")
        MODELS["pitch_deg"] = tuple(v)
    if not os.path.isdir(a.data):
        sys.exit(f"unknown_start_information: no data directory {a.data} (the shared I-376 passes)")
    pairs = [tuple(p.split(":")) for p in a.pairs] or \
        [p for g in (WEST, EAST) for p in itertools.permutations(g, 2)]
    sets = [["pitch_deg"]] + ([["pitch_deg", "roll_deg"]] if a.roll else [])
    rows = []
    print("| map → drive | channels | " + " | ".join(f"{d / 1000:g} km" for d in DISTANCES) + " |")
    print("|---|---|" + "---|" * len(DISTANCES))
    for m, dname in pairs:
        grid, road, pos, blocks, cnt = prepare(a.data, m, dname)
        if a.stats:
            for ch in MODELS:
                ok = cnt > 0
                e = blocks[ch][ok] - np.interp(pos[ok], grid, road[ch])
                print(f"{m} → {dname} {ch}: mismatch RMS {np.std(e):.3f}° over 5 m blocks", file=sys.stderr)
        for chans in sets:
            cells = []
            for D in DISTANCES:
                k = int(D / BLOCK_M)
                if k > len(cnt):
                    cells.append("—")
                    continue
                cs, chi, nv = chi2_curve(grid, road, pos, blocks, cnt, k, chans)
                if cs is None:
                    cells.append("no attitude")
                    continue
                t0 = int(np.argmin(np.abs(cs)))
                modes = chi == minimum_filter1d(chi, int(100 / STEP_M) + 1)
                other = chi[modes & (np.abs(cs) > 100.0)].min()
                b = int(np.argmin(chi))
                win = float(other - chi[t0])  # > 0: the truth beats every other mode
                rows.append({"map": m, "drive": dname, "channels": chans, "driven_m": D, "blocks": nv,
                             "truth_minus_best_chi2": float(chi[t0] - chi[b]), "best_offset_m": float(cs[b]),
                             "truth_margin_chi2": win, "chi2_per_block_at_truth": float(chi[t0] / nv)})
                cells.append(f"{win:+.0f}" if abs(cs[b]) <= 100 else f"✗ {cs[b] / 1000:+.1f} km")
            print(f"| {m[:5].replace('-', ':')} → {dname[:5].replace('-', ':')} | {'+'.join(c[:-4] for c in chans)} | "
                  + " | ".join(cells) + " |", flush=True)
    print("\ncells: ✗ = the best candidate is not the truth (its offset from it); "
          "else the truth's χ² margin over the best other mode (> 100 m away)")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
