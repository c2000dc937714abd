#!/usr/bin/env bash
# Two builds (or one build under two environments) side by side: A and B run at the same time, each
# pinned to its own core, the cores swapped every round, and each round's B/A ratio taken per phase.
# On a shared guest whose speed moves by tens of per cent within minutes (the other tenants of the
# host's cores and memory), two runs in turn compare two machines; two runs at once meet the same
# host. For one-thread benchmarks on a machine with two cores or more.
#
#   A=path/to/demverify B=other/demverify bash bench/ab.sh 6 fcc --per-layer 20 --layers 40 --steps 1000
#   ENV_B="DV_X=1" bash bench/ab.sh 6 fcc ...      (one build, B with an environment of its own)
#
# Prints, per phase of `bench fcc` (and the wall time of any bench), the rounds' figures of each side
# in ns a particle-step and the median and range of B/A, with the CPU model.
set -euo pipefail
cd "$(dirname "$0")/.."
rounds="${1:?usage: bench/ab.sh ROUNDS BENCH-ARGS...}"
shift
A="${A:-target/release/demverify}"
B="${B:-$A}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
for r in $(seq "$rounds"); do
    if [ $((r % 2)) = 1 ]; then ca=0 cb=1; else ca=1 cb=0; fi
    # shellcheck disable=SC2086
    env ${ENV_A:-} taskset -c "$ca" "$A" bench "$@" --threads 1 --repeats 1 > "$work/a$r.json" &
    # shellcheck disable=SC2086
    env ${ENV_B:-} taskset -c "$cb" "$B" bench "$@" --threads 1 --repeats 1 > "$work/b$r.json" &
    wait
done
exec python3 - "$work" "$rounds" <<'PY'
import json, statistics, subprocess, sys

work, rounds = sys.argv[1], int(sys.argv[2])
cpu = next(l.split(":", 1)[1].strip() for l in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines() if l.startswith("Model name:"))


def figures(path):
    d = json.loads(open(path).read().strip().splitlines()[-1])
    n = d["particles"] * d["steps"]
    out = {k: v / n * 1e9 for k, v in d.get("phases_s", {}).items() if v > 0}
    out["wall"] = d["wall_s"] / n * 1e9
    return out


a = [figures(f"{work}/a{r + 1}.json") for r in range(rounds)]
b = [figures(f"{work}/b{r + 1}.json") for r in range(rounds)]
print(f"CPU: {cpu}; {rounds} rounds, A and B at once on two cores, swapped each round (ns a particle-step)")
for key in a[0]:
    if not all(key in x for x in a + b):
        continue
    ratios = [y[key] / x[key] for x, y in zip(a, b)]
    fa = " ".join(f"{x[key]:.2f}" for x in a)
    fb = " ".join(f"{y[key]:.2f}" for y in b)
    print(f"{key:12} A {fa} | B {fb} | B/A {statistics.median(ratios):.3f} ({min(ratios):.3f}–{max(ratios):.3f})")
PY
