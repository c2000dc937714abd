#!/usr/bin/env bash
# Runs demverify's benchmarks and the same workloads in LAMMPS (Debian's `lammps`, `lmp`) in turn,
# and prints particle-steps per second of each, the ratios, and peak memory, with the CPU model.
# Three LAMMPS columns for the FCC: fcc.in (gran/hertz/history, LAMMPS' fastest granular style,
# remap x), fcc-mindlin.in (pair granular's Hertz–Mindlin, the law the cases use) with remap x, and
# the same with remap v (the setting that gives Thornton's values; see the decks). All with newton
# on, LAMMPS' faster setting. Two-thread rows set our 2 threads against LAMMPS on 2 MPI ranks.
# LAMMPS' figure is its "Loop time" (the run without setup, timed as a whole: `timer loop`); ours
# is the shear phase of `bench fcc` (with the stress and the servo every step, which the decks do
# not compute) or `bench incline`.
#
# A shared machine's speed drifts by tens of per cent within minutes, so a row is ROUNDS rounds
# (default 3, 2 at 432,000 spheres): each round runs every program of the row once, one after the
# other (ours with --repeats 1, as LAMMPS runs once), and takes our ratio to each peer from that
# round. A cell shows the median figure of the rounds and the median of the rounds' ratios, with
# their range: two programs timed minutes apart would otherwise compare two machines.
#
# QUICK=1 leaves out the 432,000-sphere rows (about 7 of the script's 12 minutes on a 2-core Zen 5);
# SIZES picks rows (below). Each FCC run takes ten samples of its shear: 300 steps at 432,000
# spheres keep the sampling as small a share of the steps as at the other sizes.
set -euo pipefail
cd "$(dirname "$0")/.."
# LMP names the LAMMPS binary (default: Debian's `lmp`; bench/lammps/build-native.sh builds one for
# this CPU).
export LMP="${LMP:-lmp}"
command -v "$LMP" >/dev/null || { echo "needs LAMMPS: apt-get install lammps (or LMP=path)" >&2; exit 2; }
cargo build --release --quiet
exec python3 - <<'PY'
import json, os, re, statistics, subprocess

BIN = "target/release/demverify"
LMP = os.environ["LMP"]
# Open MPI 4.1 still binds each rank to a core with --oversubscribe (`--report-bindings`: [B/.] and
# [./B]); `--bind-to core` timed the same (16,000 spheres, three rounds in turn).
MPI = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", "2"]


def lammps(ranks, deck, **var):
    """One LAMMPS run: (particle-steps/s from its Loop time, peak RSS bytes of its largest process)."""
    run = (MPI if ranks > 1 else []) + [LMP, "-in", f"bench/lammps/{deck}", "-log", "none", "-echo", "none"]
    for k, v in var.items():
        run += ["-var", k, str(v)]
    out = subprocess.run(["/usr/bin/time", "-f", "rss %M"] + run, capture_output=True, text=True, check=True)
    text = out.stdout + out.stderr
    # Loop time of T on P procs for S steps with N atoms
    m = re.search(r"^Loop time of (\S+) on \S+ procs for (\S+) steps with (\S+) atoms", text, re.M)
    rss = re.search(r"^rss (\d+)", text, re.M)
    return float(m.group(3)) * float(m.group(2)) / float(m.group(1)), int(rss.group(1)) * 1024


def ours(*args):
    out = subprocess.run([BIN, "bench", *args, "--repeats", "1"], capture_output=True, text=True, check=True)
    d = json.loads(out.stdout)
    return d["particle_steps_per_s"], d.get("peak_rss_bytes") or 0


def cell(rounds, of, to=None):
    """Median figure of the rounds; with `to`, our median ratio to it over the rounds and its range."""
    fig = statistics.median(r[of][0] for r in rounds)
    if to is None:
        return f"{fig:.3g}"
    ratios = [r[to][0] / r[of][0] for r in rounds]
    return f"{fig:.3g} ({statistics.median(ratios):.2f}x, {min(ratios):.2f}–{max(ratios):.2f})"


def row(label, rounds, ours_key, peers):
    cells = [cell(rounds, p, ours_key) if p else "" for p in peers]
    print(f"| {label} | {cell(rounds, ours_key)} | " + " | ".join(cells) + " |", flush=True)


cpu = next(l.split(":", 1)[1].strip() for l in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines() if l.startswith("Model name:"))
version = re.search(r"Simulator - (.*)", subprocess.run([LMP, "-h"], capture_output=True, text=True).stdout)
print(f"CPU: {cpu}, {os.cpu_count()} cores; LAMMPS {version.group(1).strip() if version else '?'} ({LMP})")
print("Each cell: the median of the rounds' figures (particle-steps/s) and of our ratio to it in each round, with its range.")
print()
print("| workload | demverify | LAMMPS gran/hertz/history, remap x | LAMMPS granular Hertz–Mindlin, remap x | the same, remap v |")
print("| --- | --- | --- | --- | --- |")
count = int(os.environ.get("ROUNDS", "3"))
# The deck is undamped; ours runs the same law (--restitution 1) and, for reference, Table 1's damped one.
rounds = [
    {
        "ours": ours("incline", "--steps", "2000000", "--restitution", "1"),
        "damped": ours("incline", "--steps", "2000000"),
        "lammps": lammps(1, "incline.in", steps=2000000),
    }
    for _ in range(count)
]
row("1 sphere on a plane, undamped as the deck, 2e6 steps", rounds, "ours", ["lammps"])
row("  ours with Table 1's damping (e = 0.051; no LAMMPS counterpart), against the undamped deck", rounds, "damped", ["lammps"])

sizes = ["8 8 4000 4 4", "20 40 1000 10 20", "30 60 300 15 30", "60 120 300 30 60"]
if os.environ.get("QUICK") == "1":
    sizes = sizes[:3]
# SIZES="60 120 300 30 60" (sizes separated by ';') runs those rows alone, the incline's included.
if os.environ.get("SIZES"):
    sizes = os.environ["SIZES"].split(";")
for size in sizes:
    k, layers, steps, nx, nz = map(int, size.split())
    n = k * k * layers
    deck = dict(nx=nx, nz=nz, steps=steps)
    fcc = ["fcc", "--per-layer", str(k), "--layers", str(layers), "--steps", str(steps)]
    rounds = []
    for _ in range(int(os.environ.get("ROUNDS", "2" if n > 100000 else "3"))):
        r = {
            "one": ours(*fcc, "--threads", "1"),
            "fast": lammps(1, "fcc.in", **deck),
            "mindlin": lammps(1, "fcc-mindlin.in", **deck),
            "remap_v": lammps(1, "fcc-mindlin.in", remap="v", **deck),
        }
        if n >= 16000:
            r["two"] = ours(*fcc, "--threads", "2")
            r["remap_v2"] = lammps(2, "fcc-mindlin.in", remap="v", **deck)
        rounds.append(r)
    row(f"FCC {n}, {steps} steps, 1 thread / 1 rank", rounds, "one", ["fast", "mindlin", "remap_v"])
    if n >= 16000:
        row(f"FCC {n}, 2 threads / 2 ranks", rounds, "two", ["", "", "remap_v2"])
        ratios = [r["two"][0] / r["one"][0] for r in rounds]
        print(f"|   our 2 threads against our 1 thread at {n} | {statistics.median(ratios):.2f}x, {min(ratios):.2f}–{max(ratios):.2f} | | | |")
        mem = " | ".join(f"{r[key][1] / n:.0f}" for r in rounds[:1] for key in ["one", "fast", "mindlin", "remap_v"])
        print(f"|   peak memory at {n}, 1 thread / 1 rank (bytes per sphere) | {mem} |", flush=True)
PY
