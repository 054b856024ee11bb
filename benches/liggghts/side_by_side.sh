#!/bin/bash
# sable against LIGGGHTS on settle_3d (docs/performance.md, "Against LIGGGHTS on the same scene"):
# LIGGGHTS starts from sable's first frame, then the two codes run
#   - one after the other, on 1 thread / 1 rank and on 2 threads / 2 ranks, ROUNDS times;
#   - paired on one core each (taskset), at the same time and then with the cores swapped, so
#     that both see the same load on a busy host.
# Prints wall seconds per run (sable: the whole command; LIGGGHTS: its loop time).
#
#   bash benches/liggghts/side_by_side.sh [sable binary] [rounds]
#
# Needs liggghts and mpirun (Debian: liggghts, openmpi-bin), python3 and taskset.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
sable=$(realpath "${1:-$here/../../target/release/sable}")
rounds=${2:-2}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
sed -e 's/^duration = .*/duration = 1.0e-6/' -e 's/^output_interval = .*/output_interval = 1.0e-6/' "$here/settle_3d.toml" > start.toml
"$sable" run start.toml --backend cpu --frames csv --out start > /dev/null 2>&1
python3 "$here/data_from_frame.py" start/frames/000000.csv "$here/settle_3d.toml" > settle_3d.data
cp "$here/settle_3d.in" .

run_sable() { # threads, core list (empty: any), output dir
    local s e
    s=$(date +%s.%N)
    RAYON_NUM_THREADS=$1 ${2:+taskset -c $2} "$sable" run "$here/settle_3d.toml" --backend cpu --frames csv --out "$3" --overwrite > /dev/null 2>&1
    e=$(date +%s.%N)
    python3 -c "print(f'{$e - $s:.2f}')"
}
run_liggghts() { # ranks, core list (empty: any), directory
    mkdir -p "$3" && cp settle_3d.data settle_3d.in "$3/"
    (cd "$3" && if [ "$1" = 1 ]; then ${2:+taskset -c $2} liggghts -in settle_3d.in > log.txt; \
        else mpirun --allow-run-as-root -np "$1" liggghts -in settle_3d.in > log.txt; fi)
    awk '/Loop time/ {print $4}' "$3/log.liggghts"
}

for r in $(seq "$rounds"); do
    for t in 1 2; do
        echo "round $r, $t thread(s)/rank(s): sable $(run_sable $t "" s_$t) s, LIGGGHTS $(run_liggghts $t "" l_$t) s"
    done
done
for cores in "0 1" "1 0"; do
    read -r a b <<< "$cores"
    run_sable 1 "$a" s_pair > sable.time &
    run_liggghts 1 "$b" l_pair > liggghts.time &
    wait
    echo "paired, sable on core $a: $(cat sable.time) s, LIGGGHTS on core $b: $(cat liggghts.time) s"
done
