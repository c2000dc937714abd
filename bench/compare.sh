#!/usr/bin/env bash
# Runs demverify's benchmarks and the same workloads in LAMMPS (Debian's `lammps`, `lmp`) one after
# the other, and prints particle-steps per second of each, the ratios, and peak memory, with the CPU
# model. Three LAMMPS columns for the FCC: fcc.in (gran/hertz/history, LAMMPS' fastest granular
# style, remap x), fcc-mindlin.in (pair granular's Hertz–Mindlin, the law the cases use) with
# remap x, and the same with remap v (the setting that gives Thornton's values; see the decks).
# All with newton on, LAMMPS' faster setting. Two-thread rows set our 2 threads against LAMMPS on
# 2 MPI ranks. LAMMPS' figure is its "Loop time" (the run, without setup); ours is the shear phase of
# `bench fcc` (with the stress and the servo every step, which the decks do not compute).
# QUICK=1 leaves out the 432,000-sphere rows (about 12 minutes of the script's 20 on 2 cores);
# SIZES picks rows (below).
# Each FCC run takes ten samples of its shear: 300 steps at 432,000 spheres keep the sampling as
# small a share of the steps as at the other sizes.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v lmp >/dev/null || { echo "needs LAMMPS: apt-get install lammps" >&2; exit 2; }
cargo build --release --quiet
bin=target/release/demverify
mpi=(mpirun --allow-run-as-root --oversubscribe -np 2)
lammps() { # repeats, ranks, deck, vars...; prints "particle-steps/s peak-RSS-bytes" (best of repeats)
  local repeats=$1 ranks=$2 deck=$3; shift 3
  local best=0 rss=0
  for _ in $(seq "$repeats"); do
    local run=(lmp) out
    [ "$ranks" -gt 1 ] && run=("${mpi[@]}" lmp)
    out=$(/usr/bin/time -f "rss %M" "${run[@]}" -in "bench/lammps/$deck" "$@" -log none -echo none 2>&1)
    local r; r=$(echo "$out" | grep "^Loop time" | awk '{print $(NF-4)*$(NF-1)/$4}')
    local m; m=$(echo "$out" | awk '/^rss/ {print $2 * 1024}')
    best=$(python3 -c "print(max($best, $r))")
    rss=$(python3 -c "print(max($rss, $m))")
  done
  echo "$best $rss"
}
ours() { # bench args...; prints "particle-steps/s peak-RSS-bytes"
  "$bin" bench "$@" | python3 -c "import json,sys; d=json.load(sys.stdin); print(d['particle_steps_per_s'], d.get('peak_rss_bytes') or 0)"
}
row() { # label, "ours rss", "peer rss"...; one line, each peer with our ratio to it
  python3 - "$@" <<'PY'
import sys
label, ours, *peers = sys.argv[1:]
o = float(ours.split()[0])
cells = " | ".join(f"{float(p.split()[0]):.3g} ({o / float(p.split()[0]):.2f}x)" if p.strip() else "" for p in peers)
print(f"| {label} | {o:.3g} | {cells} |")
PY
}
cpu=$(lscpu | sed -n 's/^Model name: *//p' | head -1)
echo "CPU: $cpu, $(nproc) cores; LAMMPS $(lmp -h | grep -m1 -o 'Simulator - .*' | sed 's/Simulator - //')"
echo
echo "| workload | demverify | LAMMPS gran/hertz/history, remap x | LAMMPS granular Hertz–Mindlin, remap x | the same, remap v |"
echo "| --- | --- | --- | --- | --- |"
row "1 sphere on a plane, 2e6 steps" "$(ours incline --steps 2000000)" "$(lammps 3 1 incline.in -var steps 2000000)"
sizes=("8 8 4000 4 4" "20 40 1000 10 20" "30 60 300 15 30" "60 120 300 30 60")
[ "${QUICK:-0}" = 1 ] && sizes=("${sizes[@]:0:3}")
# SIZES="60 120 300 30 60" (sizes separated by ';') runs those rows alone, the incline's included.
[ -n "${SIZES:-}" ] && IFS=';' read -ra sizes <<<"$SIZES"
for size in "${sizes[@]}"; do
  read -r k layers steps nx nz <<<"$size"
  n=$((k * k * layers))
  repeats=3
  [ "$n" -gt 100000 ] && repeats=2
  deck=(-var nx "$nx" -var nz "$nz" -var steps "$steps")
  one=$(ours fcc --per-layer "$k" --layers "$layers" --steps "$steps" --threads 1)
  fast=$(lammps "$repeats" 1 fcc.in "${deck[@]}")
  mindlin=$(lammps "$repeats" 1 fcc-mindlin.in "${deck[@]}")
  remap_v=$(lammps "$repeats" 1 fcc-mindlin.in "${deck[@]}" -var remap v)
  row "FCC $n, $steps steps, 1 thread / 1 rank" "$one" "$fast" "$mindlin" "$remap_v"
  if [ "$n" -ge 16000 ]; then
    two=$(ours fcc --per-layer "$k" --layers "$layers" --steps "$steps" --threads 2)
    remap_v2=$(lammps "$repeats" 2 fcc-mindlin.in "${deck[@]}" -var remap v)
    row "FCC $n, 2 threads / 2 ranks" "$two" "" "" "$remap_v2"
    python3 -c "print(f'|   our 2 threads against our 1 thread at $n | {float(\"${two%% *}\") / float(\"${one%% *}\"):.2f}x | | | |')"
    python3 -c "print(f'|   peak memory at $n, 1 thread / 1 rank (bytes per sphere) | {float(\"${one#* }\") / $n:.0f} | {float(\"${fast#* }\") / $n:.0f} | {float(\"${mindlin#* }\") / $n:.0f} | {float(\"${remap_v#* }\") / $n:.0f} |')"
  fi
done
