#!/usr/bin/python3
"""Independent check of millsim's breakage rates: Eq. 7 recomputed from the spectra stored in
`millsim dem` / `millsim k` output files, written from docs/case/coupling.md without any of
millsim's code (bin-mean rule: a bin contributes f_coll,l (S_l/(n_l m) - E_m,min) iff its mean
is above the threshold; overflow/underflow counters are two more bins).

    bench/validation/eq7_check.py --f-mat F --xe-min X RUN.h5 [RUN.h5 ...] [--measure dissipated|collision]

Prints per run and feed class: k (1/min), the 95 % batch-means half-width over the sampling
windows (Student t), the sampled time, and the contributing energy rate (W/kg).
"""
import argparse
import math

import h5py
import numpy as np

# Two-sided 97.5 % Student t quantiles for n - 1 = 1..30 degrees of freedom.
T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
        2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
        2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


def rates(h, f_mat, xe_min, measure):
    s = h["dem/spectrum"]
    E = np.asarray(s["energy"][()])[:, measure]        # [window][class][type][bin], J
    n = np.asarray(s["impacts"][()])[:, measure]
    Eo = np.asarray(s["overflow_energy"][()])[:, measure]
    no = np.asarray(s["overflow_impacts"][()])[:, measure]
    Eu = np.asarray(s["underflow_energy"][()])[:, measure]
    nu = np.asarray(s["underflow_impacts"][()])[:, measure]
    E = np.concatenate([E, Eo[..., None], Eu[..., None]], axis=-1)
    n = np.concatenate([n, no[..., None], nu[..., None]], axis=-1)
    tw = np.asarray(s["window_time"][()])
    T = tw.sum()
    out = []
    for c in range(E.shape[1]):
        x = float(s["class_size"][c])
        m = float(s["class_mass"][c])
        cnt = float(s["class_count"][c])
        emin = xe_min / x
        S = E[:, c].sum(axis=0)              # [type][bin], whole run
        N = n[:, c].sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(N > 0, S / (N * m), 0.0)   # bin-mean E_m, J/kg
        excess = np.where((N > 0) & (mean > emin), mean - emin, 0.0)
        contrib = (N * excess).sum() / (cnt * T)        # W/kg, Eq. 7 sum
        k = f_mat * x * contrib                          # 1/s
        # Batch means: window w with the same bin means.
        kw = np.array([f_mat * x * (n[w, c] * excess).sum() / (cnt * tw[w]) for w in range(len(tw))])
        nw = len(tw)
        if nw > 1:
            var = nw / (nw - 1) * (((tw / T) ** 2) * (kw - k) ** 2).sum()
            half = T975[min(nw - 2, len(T975) - 1)] * math.sqrt(var)
        else:
            half = float("nan")
        out.append((c, x, k * 60, half * 60, T, contrib))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--f-mat", type=float, required=True, help="kg/(J m)")
    ap.add_argument("--xe-min", type=float, required=True, help="J m/kg")
    ap.add_argument("--measure", choices=["dissipated", "collision"], default="dissipated")
    a = ap.parse_args()
    mi = 0 if a.measure == "dissipated" else 1
    print("%-28s %5s %8s %12s %12s %9s %14s" % ("run", "class", "x (mm)", "k (1/min)", "+- 95 %", "T (s)", "E'_m (W/kg)"))
    for r in a.runs:
        with h5py.File(r, "r") as h:
            for c, x, k, half, T, contrib in rates(h, a.f_mat, a.xe_min, mi):
                print("%-28s %5d %8.3f %12.5g %12.3g %9.2f %14.5g" % (r, c, x * 1e3, k, half, T, contrib))


if __name__ == "__main__":
    main()
