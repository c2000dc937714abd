#!/usr/bin/env bash
# Runs demverify's benchmarks and the same workloads in LAMMPS (Debian's `lammps`, `lmp`) one after
# the other, and prints particle-steps per second of each and the ratios. Two LAMMPS decks for the
# FCC: fcc.in (gran/hertz/history, LAMMPS' fastest granular style) and fcc-mindlin.in (pair
# granular's Hertz–Mindlin, the law the cases use). Both run with newton on, LAMMPS' faster setting
# on one process.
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
row() { # label, ours, LAMMPS..., prints one line with the ratio to each
  python3 - "$@" <<'PY'
import sys
label, ours, *peers = sys.argv[1:]
cells = "   ".join(f"LAMMPS {float(p):>9.3g} (x{float(ours) / float(p):5.2f})" for p in peers)
print(f"{label:<34} demverify {float(ours):>9.3g}   {cells}")
PY
}
echo "particle-steps/s; FCC columns: gran/hertz/history, then pair granular Hertz–Mindlin"
row "incline, 1 sphere, 1 thread" "$(ours incline --steps 2000000)" "$(lammps incline.in -var steps 2000000)"
for size in "8 8 4000 4 4" "20 40 300 10 20"; do
  read -r k layers steps nx nz <<<"$size"
  n=$((k * k * layers))
  deck=(-var nx "$nx" -var nz "$nz" -var steps "$steps")
  fast=$(lammps fcc.in "${deck[@]}")
  mindlin=$(lammps fcc-mindlin.in "${deck[@]}")
  row "fcc $n, 1 thread" "$(ours fcc --per-layer "$k" --layers "$layers" --steps "$steps" --threads 1)" "$fast" "$mindlin"
done
one=$(ours fcc --per-layer 20 --layers 40 --steps 300 --threads 1)
two=$(ours fcc --per-layer 20 --layers 40 --steps 300 --threads 2)
python3 -c "print(f'fcc 16000, 2 threads: {float($two):.3g}, x{float($two) / float($one):.2f} our 1 thread ({float($one):.3g})')"
