#!/usr/bin/env bash
# Runs demverify's benchmarks and the same workloads in LAMMPS (Debian's `lammps`, `lmp`) one after
# the other, and prints particle-steps per second of both and their ratio.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v lmp >/dev/null || { echo "needs LAMMPS: apt-get install lammps" >&2; exit 2; }
cargo build --release --quiet
bin=target/release/demverify
lammps() { # deck, vars..., prints particle-steps per second (best of 3)
  local deck=$1; shift
  local best=0
  for _ in 1 2 3; do
    local line; line=$(lmp -in "bench/lammps/$deck" "$@" -log none -echo none | grep "^Loop time")
    local r; r=$(echo "$line" | awk '{print $(NF-4)*$(NF-1)/$4}')
    best=$(python3 -c "print(max($best, $r))")
  done
  echo "$best"
}
ours() { "$bin" bench "$@" | python3 -c "import json,sys; print(json.load(sys.stdin)['particle_steps_per_s'])"; }
row() { python3 -c "print(f'{\"$1\":<34} demverify {float($2):>12.4g}   LAMMPS {float($3):>12.4g}   ratio {float($2)/float($3):6.2f}')"; }
row "incline, 1 sphere, 1 thread" "$(ours incline --steps 2000000)" "$(lammps incline.in -var steps 2000000)"
row "fcc 512, 1 thread" "$(ours fcc --per-layer 8 --layers 8 --steps 4000 --threads 1)" "$(lammps fcc.in -var nx 4 -var nz 4 -var steps 4000)"
row "fcc 16000, 1 thread" "$(ours fcc --per-layer 20 --layers 40 --steps 300 --threads 1)" "$(lammps fcc.in -var nx 10 -var nz 20 -var steps 300)"
row "fcc 16000, 2 threads (vs LAMMPS 1)" "$(ours fcc --per-layer 20 --layers 40 --steps 300 --threads 2)" "$(lammps fcc.in -var nx 10 -var nz 20 -var steps 300)"
