"""LIGGGHTS side of bench/dem_throughput: prepare steady states, time runs, check the physics.

Used by bench/dem_throughput (import) and runnable alone:

    /usr/bin/python3 bench/peer/liggghts.py prepare 30-3 [--work DIR]
    /usr/bin/python3 bench/peer/liggghts.py time 30-3 --np 2 --steps 20000 [--work DIR]

The decks (setup.in, time.in and the files they include) live next to this file; the drum STL
and the restarts go to the work directory (default out/dem_throughput/ in the repository).
"""
import argparse
import os
import re
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
DEFAULT_WORK = os.path.join(REPO, "out", "dem_throughput")

# Particle counts of the half-length mills (science.md §5), as in case_<name>.in.
CASES = {"30-3": 17 + 3290, "5-3": 3820 + 3290, "3-1.5": 17684 + 26320}

# The peer's best configuration on this machine (docs/performance.md): Verlet skin and
# atom sorting.  "bin" is the only neighbour style LIGGGHTS 3.8 accepts with mesh walls.
BEST = {"skin": "0.002", "nstyle": "bin", "sortevery": "1000", "sortbin": "0.0"}

LOOP_RE = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")
SECT_RE = re.compile(r"^(Pair|Neigh|Comm|Outpt|Other|Modify)\s+time \(%\) = ([0-9.eE+-]+) \(([0-9.eE+-]+)\)",
                     re.M)


def liggghts_binary():
    exe = shutil.which("liggghts")
    if not exe:
        raise RuntimeError("liggghts not found: apt-get install liggghts openmpi-bin")
    return exe


def command(nprocs, deck, variables, log):
    """argv for one LIGGGHTS run (mpirun for nprocs > 1; 1 process runs without mpirun)."""
    argv = [liggghts_binary(), "-in", deck, "-log", log, "-echo", "none"]
    for k, v in variables.items():
        argv += ["-var", k, str(v)]
    if nprocs > 1:
        argv = ["mpirun", "-np", str(nprocs), "--allow-run-as-root", "--bind-to", "none"] + argv
    return argv


def loadavg():
    with open("/proc/loadavg") as f:
        return float(f.read().split()[0])


def run_timed(argv, cwd, out_path, timeout=None, env=None):
    """Run argv under /usr/bin/time -v; returns (rc, wall_s, maxrss_kib, user_s, sys_s)."""
    tfile = out_path + ".time"
    full = ["/usr/bin/time", "-v", "-o", tfile] + argv
    t0 = time.monotonic()
    with open(out_path, "w") as out:
        rc = subprocess.call(full, cwd=cwd, stdout=out, stderr=subprocess.STDOUT, timeout=timeout, env=env)
    wall = time.monotonic() - t0
    rss = user = sys_ = float("nan")
    if os.path.exists(tfile):
        txt = open(tfile).read()
        m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", txt)
        rss = float(m.group(1)) if m else rss
        m = re.search(r"User time \(seconds\): ([0-9.]+)", txt)
        user = float(m.group(1)) if m else user
        m = re.search(r"System time \(seconds\): ([0-9.]+)", txt)
        sys_ = float(m.group(1)) if m else sys_
    return rc, wall, rss, user, sys_


def make_stl(work):
    stl = os.path.join(work, "drum.stl")
    if not os.path.exists(stl):
        subprocess.check_call(["/usr/bin/python3", os.path.join(HERE, "make_drum_stl.py"), "-o", stl])
    return stl


def restart_path(work, case):
    return os.path.join(work, "restart_%s.bin" % case)


def prepare(case, work, nprocs=2, spinup_s=2.0, settle_s=0.5, force=False, say=print, steady=True):
    """Insert, settle, spin up once; writes restart_<case>.bin. Returns the restart path.
    steady: the set-up must end in the steady state (check_setup); False for a short spin-up
    (a state for timing at an equal preparation, not a steady bed)."""
    os.makedirs(work, exist_ok=True)
    stl = make_stl(work)
    rst = restart_path(work, case)
    if os.path.exists(rst) and not force:
        return rst
    log = os.path.join(work, "setup_%s.log" % case)
    out = os.path.join(work, "setup_%s.out" % case)
    variables = dict(BEST, case=case, dir=HERE, out=work, stl=stl, settle_s=settle_s,
                     spinup_s=spinup_s)
    say("LIGGGHTS %s: insert, settle %.2f s, spin up %.2f s (%d procs) -> %s"
        % (case, settle_s, spinup_s, nprocs, rst))
    rc, wall, _, _, _ = run_timed(command(nprocs, os.path.join(HERE, "setup.in"), variables, log),
                                  work, out)
    if rc != 0 or not os.path.exists(rst):
        raise RuntimeError("LIGGGHTS set-up of %s failed (rc %d); see %s" % (case, rc, out))
    say("  done in %.0f s; %s" % (wall, check_setup(log, CASES[case], steady=steady)))
    say("  final state: " + check_dump(os.path.join(work, "final_%s.dump" % case)))
    return rst


def thermo_rows(log):
    """Thermo rows of setup.in's diagnostics (step tsim atoms ke rke vmean rmax xmin xmax wmean
    ycm zcm npp), in order."""
    rows = []
    cols = None
    for line in open(log, errors="replace"):
        f = line.split()
        if f and f[0] == "Step" and "vmean" in f:
            cols = f
            continue
        if cols and len(f) == len(cols):
            try:
                vals = [float(x) for x in f]
            except ValueError:
                continue
            rows.append(dict(zip(cols, vals)))
    return rows


def check_setup(log, n_expected, steady=True):
    """Physics checks of a set-up log; returns a one-line summary, raises on failure (steady:
    the steady-state test too)."""
    rows = thermo_rows(log)
    if not rows:
        raise RuntimeError("%s: no diagnostics found" % log)
    last = rows[-1]
    problems = []
    if int(last["Atoms"]) != n_expected:
        problems.append("%d particles, expected %d" % (last["Atoms"], n_expected))
    # Outermost particle surface over the whole run once all particles are in.
    full = [r for r in rows if int(r["Atoms"]) == n_expected]
    rmax = max(r["rmax"] for r in full)
    xmin = min(r["xmin"] for r in full)
    xmax = max(r["xmax"] for r in full)
    # Allowed overlap with the walls: 1 mm (soft contacts, G = 1e7 Pa; a 30 mm ball falling
    # 0.1 m overlaps a wall by about 1.5 mm at peak); a particle outside would be cm out.
    if rmax > 0.072 + 1e-3 or xmin < -1e-3 or xmax > 0.0645 + 1e-3:
        problems.append("particle surface outside the drum (r %.4f, x %.4f..%.4f)" % (rmax, xmin, xmax))
    # Steady state: mean speed over the last drum revolution (0.556 s at 108 rpm; the bed's
    # motion is periodic with it) within 5 % of that over the revolution before.
    rev = 60.0 / 108.0
    t_end = last["tsim"]
    a = [r["vmean"] for r in rows if t_end - rev < r["tsim"] <= t_end]
    b = [r["vmean"] for r in rows if t_end - 2 * rev < r["tsim"] <= t_end - rev]
    va = sum(a) / len(a)
    vb = sum(b) / len(b) if b else float("nan")
    if steady and not (abs(va - vb) <= 0.05 * va):
        problems.append("not steady: mean speed %.4f m/s (last revolution) vs %.4f (the one before)"
                        % (va, vb))
    wmean = sum(r["wmean"] for r in rows if t_end - rev < r["tsim"] <= t_end) / len(a)
    npp = sum(r["npp"] for r in rows if t_end - rev < r["tsim"] <= t_end) / len(a)
    ycm = sum(r["ycm"] for r in rows if t_end - rev < r["tsim"] <= t_end) / len(a)
    summary = ("last revolution: mean speed %.3f m/s (revolution before %.3f), mean angular speed of the bed "
               "about the axis %.2f rad/s (drum 11.31), bed centre of mass y = %+.1f mm, "
               "%.0f particle-particle contacts (%.2f per particle), outermost surface r = %.2f mm, "
               "x = %.2f..%.2f mm" % (va, vb, wmean, 1e3 * ycm, npp, 2 * npp / n_expected,
                                      1e3 * rmax, 1e3 * xmin, 1e3 * xmax))
    if problems:
        raise RuntimeError("%s: %s; %s" % (log, "; ".join(problems), summary))
    return summary


def check_dump(dump, R=0.072, L=0.0645, omega=108 * 2 * 3.141592653589793 / 60):
    """Independent check of the final state from positions (numpy/scipy): contacts by
    overlap, particles against the drum, bed motion. Returns a one-line summary."""
    import numpy as np
    from scipy.spatial import cKDTree
    with open(dump) as f:
        lines = f.readlines()
    i = next(k for k, l in enumerate(lines) if l.startswith("ITEM: ATOMS"))
    cols = lines[i].split()[2:]
    d = np.loadtxt(lines[i + 1:])
    c = {n: d[:, k] for k, n in enumerate(cols)}
    x = np.column_stack([c["x"], c["y"], c["z"]])
    r = c["radius"]
    tree = cKDTree(x)
    pairs = tree.query_pairs(2 * r.max() + 1e-9, output_type="ndarray")
    gap = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1) - r[pairs[:, 0]] - r[pairs[:, 1]]
    touching = pairs[gap < 0]
    n = len(r)
    rho = np.hypot(c["y"], c["z"])
    # The shell is a 48-gon between the inscribed radius R cos(pi/48) and R.
    shell = np.count_nonzero(rho + r > R * np.cos(np.pi / 48))
    caps = np.count_nonzero(c["x"] - r < 0) + np.count_nonzero(c["x"] + r > L)
    # Bed motion: mean tangential velocity of particles near the shell vs the wall's omega R.
    vt = (c["y"] * c["vz"] - c["z"] * c["vy"]) / np.maximum(rho, 1e-12)
    near = rho + r > R - 0.002
    return ("%d particles, %d overlapping pairs (%.2f contacts per particle), "
            "%d touching the shell (+ %d the caps), deepest wall overlap %.3f mm, "
            "tangential speed next to the shell %.3f m/s (wall %.3f m/s), bed centre of mass "
            "(y, z) = (%+.1f, %+.1f) mm"
            % (n, len(touching), 2.0 * len(touching) / n, shell, caps,
               1e3 * max(0.0, (rho + r).max() - R * np.cos(np.pi / 48)), vt[near].mean(),
               omega * R, 1e3 * c["y"].mean(), 1e3 * c["z"].mean()))


def time_run(case, work, nprocs, steps, tag="", extra=None):
    """One timing run from the restart. Returns a dict with the throughput and the context."""
    rst = restart_path(work, case)
    if not os.path.exists(rst):
        raise RuntimeError("no restart for %s: run prepare first" % case)
    variables = dict(BEST, case=case, dir=HERE, stl=make_stl(work), rst=rst, nsteps=steps)
    variables.update(extra or {})
    base = os.path.join(work, "time_%s_np%d%s" % (case, nprocs, tag))
    load0 = loadavg()
    rc, wall, rss, user, sys_ = run_timed(command(nprocs, os.path.join(HERE, "time.in"), variables,
                                                  base + ".log"), work, base + ".out")
    txt = open(base + ".out", errors="replace").read()
    m = None
    for m in LOOP_RE.finditer(txt):
        pass
    if rc != 0 or m is None:
        raise RuntimeError("LIGGGHTS timing run failed (rc %d); see %s.out" % (rc, base))
    loop, procs, nsteps, natoms = float(m.group(1)), int(m.group(2)), int(m.group(3)), int(m.group(4))
    sections = {k: float(v) for k, v, _ in SECT_RE.findall(txt[m.start():])}
    return {"code": "LIGGGHTS", "case": case, "threads": procs, "steps": nsteps, "particles": natoms,
            "seconds": loop, "psps": natoms * nsteps / loop, "load": load0, "load_after": loadavg(),
            "maxrss_kib": rss, "cpu_s": user + sys_, "wall_s": wall, "sections": sections}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["prepare", "time", "check"])
    ap.add_argument("case", choices=sorted(CASES))
    ap.add_argument("--work", default=DEFAULT_WORK)
    ap.add_argument("--np", type=int, default=2)
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--spinup-s", type=float, default=2.0)
    ap.add_argument("--force", action="store_true", help="redo the set-up even if a restart exists")
    ap.add_argument("--var", action="append", default=[], metavar="NAME=VALUE",
                    help="extra LIGGGHTS variable for the timing deck (e.g. skin=0.001)")
    a = ap.parse_args()
    if a.what == "prepare":
        prepare(a.case, a.work, a.np, a.spinup_s, force=a.force)
    elif a.what == "check":
        print(check_setup(os.path.join(a.work, "setup_%s.log" % a.case), CASES[a.case]))
        print("final state: " + check_dump(os.path.join(a.work, "final_%s.dump" % a.case)))
    else:
        extra = dict(kv.split("=", 1) for kv in a.var)
        r = time_run(a.case, a.work, a.np, a.steps, extra=extra)
        print("%s %s np=%d: %d steps x %d particles in %.3f s = %.3g particle-steps/s (load %.2f)"
              % (r["code"], r["case"], r["threads"], r["steps"], r["particles"], r["seconds"],
                 r["psps"], r["load"]))
        print("  sections (s): " + ", ".join("%s %.3f" % kv for kv in r["sections"].items()))


if __name__ == "__main__":
    sys.exit(main())
