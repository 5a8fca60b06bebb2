#!/usr/bin/python3
"""Do two runs of one scene give the same impact-energy spectrum within its statistical error?
For an engine change that changes the trajectory (another order of the force sums: the bed is
chaotic, so every later contact differs), the spectra of the runs before and after are two
realisations of the same steady state and must agree to within the window-to-window spread.

    bench/validation/spectrum_compare.py BEFORE.h5 AFTER.h5 [--group G] [--min-impacts M]
                                         [--measure dissipated|collision]

Reads /dem/spectrum of two `millsim k` / `millsim dem` / `millsim run` outputs (same scene and
sampling windows). Per feed class and contact type: the impacts per window, mean and standard
error over the windows, and z = (after - before) / sqrt(se_b^2 + se_a^2). Then per coarse
energy bin (G log2-bins merged; bins with at least M impacts in the two runs together) the
same z (the last bins, short of a whole group, are left out): its median |z| (about 0.67
for two samples of one distribution) and the share of bins with |z| > 2 (about 5 %). The
bins share the runs' slow fluctuations, so their z are correlated: read them with the
totals' z. Exit status 1 if a total's |z| exceeds 3.
"""
import argparse
import sys

import h5py
import numpy as np

TYPES = ("feed-feed", "feed-media", "feed-vessel")


def load(path, measure):
    try:
        s = h5py.File(path, "r")["dem/spectrum"]
        n = np.asarray(s["impacts"][()])[:, measure]  # [window][class][type][bin]
        return n, np.asarray(s["class_size"][()])
    except (OSError, KeyError) as e:
        sys.exit("spectrum_compare: %s: cannot read /dem/spectrum/impacts and class_size (%s)" % (path, e))


def z_of(mb, sb, ma, sa):
    """z of the difference of two means with standard errors sb, sa (0 where both are 0)."""
    den = np.hypot(sb, sa)
    return (ma - mb) / den if den > 0 else 0.0


def mean_se(x):
    """Mean over the windows (axis 0) and its standard error."""
    w = x.shape[0]
    return x.mean(0), x.std(0, ddof=1) / np.sqrt(w)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--group", type=int, default=100, help="log2-bins merged into one (default 100)")
    ap.add_argument("--min-impacts", type=int, default=50, help="least impacts of a compared bin (default 50)")
    ap.add_argument("--measure", choices=("dissipated", "collision"), default="dissipated")
    a = ap.parse_args()
    if a.group < 1:
        ap.error("--group: must be at least 1, got %d" % a.group)
    m = 0 if a.measure == "dissipated" else 1
    nb, size_b = load(a.before, m)
    na, size_a = load(a.after, m)
    if nb.shape[1:] != na.shape[1:] or not np.array_equal(size_b, size_a):
        sys.exit("spectrum_compare: %s and %s have other classes or bins (shapes %s, %s)"
                 % (a.before, a.after, nb.shape, na.shape))
    if nb.shape[0] < 2 or na.shape[0] < 2:
        sys.exit("spectrum_compare: at least 2 sampling windows a run are needed for an error")
    worst = 0.0
    print("impacts per window (%s energy), mean +- standard error over the windows" % a.measure)
    for c in range(nb.shape[1]):
        for t, name in enumerate(TYPES):
            (mb, sb), (ma, sa) = mean_se(nb[:, c, t].sum(-1)), mean_se(na[:, c, t].sum(-1))
            z = z_of(mb, sb, ma, sa)
            worst = max(worst, abs(z))
            print("  class %d (%.3f mm) %-11s %12.0f +- %-9.0f %12.0f +- %-9.0f z %+.2f"
                  % (c + 1, 1e3 * size_b[c], name, mb, sb, ma, sa, z))
        (mb, sb), (ma, sa) = mean_se(nb[:, c].sum((-1, -2))), mean_se(na[:, c].sum((-1, -2)))
        z = z_of(mb, sb, ma, sa)
        worst = max(worst, abs(z))
        print("  class %d all types        %12.0f +- %-9.0f %12.0f +- %-9.0f z %+.2f" % (c + 1, mb, sb, ma, sa, z))
    G = a.group
    k = nb.shape[-1] // G * G
    cb = nb[..., :k].reshape(*nb.shape[:-1], -1, G).sum(-1)
    ca = na[..., :k].reshape(*na.shape[:-1], -1, G).sum(-1)
    (mb, sb), (ma, sa) = mean_se(cb), mean_se(ca)
    ok = (cb.sum(0) + ca.sum(0)) >= a.min_impacts
    den = np.hypot(sb, sa)
    ok &= den > 0
    zb = np.abs((ma - mb)[ok] / den[ok])
    if zb.size:
        print("energy bins of %d log2-bins with >= %d impacts: %d compared, median |z| %.2f, max %.2f, "
              "|z| > 2 in %.1f %%" % (G, a.min_impacts, zb.size, np.median(zb), zb.max(), 100.0 * (zb > 2).mean()))
    return 1 if worst > 3 else 0


if __name__ == "__main__":
    sys.exit(main())
