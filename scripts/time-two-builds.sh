#!/bin/bash
# Time two leanbake builds on the same bakes, alternating build by build within each round
# (this VM's speed drifts by phases: docs/BENCHMARKS.md), and print each bake's median wall
# time for both. For changes that promise no cost in time: build the old commit's binary in
# a worktree first. CPU time (user + system, GNU time) is printed beside the wall time: the
# disk's phases move the wall time, not the CPU.
#
#   scripts/time-two-builds.sh OLD_LEANBAKE NEW_LEANBAKE INPUT [ROUNDS] [WORKDIR]
#
# The bakes are those whose path such a change touches most: the EXR pair, the zstd KTX2
# pair and the clean layout in BC6H (BAKES="name|options;..." replaces them).
set -u
. "$(dirname "$(realpath "$0")")/lib.sh"
old=$(realpath "$1") new=$(realpath "$2") input=$(realpath "$3") rounds=${4:-5}
work=${5:-$(mktemp -d)}
mkdir -p "$work" && cd "$work" || exit 2
IFS=';' read -r -a bakes <<<"${BAKES:-exr|-o a.exr b.exr;zstd 3|--zstd 3 -o a.ktx2 b.ktx2;clean bc|--layout clean --format bc -o a.dds}"
command -v /usr/bin/time >/dev/null || { echo "needs GNU time (apt-get install time)" >&2; exit 2; }
declare -A times cpus
for ((r = 0; r < rounds; r++)); do
  for b in "${bakes[@]}"; do
    name=${b%%|*} args=${b#*|}
    for side in old new; do
      bin=$old && [ $side = new ] && bin=$new
      rm -f a.* b.*
      t0=$(date +%s%N)
      # shellcheck disable=SC2086
      /usr/bin/time -o cpu.txt -f '%U %S' "$bin" -q "$input" --assume-linear --max-memory 1048576 $args || exit 1
      t1=$(date +%s%N)
      times[$side $name]+="$(((t1 - t0) / 1000000)) "
      read -r user sys <cpu.txt
      cpus[$side $name]+="$(echo "$user + $sys" | bc) "
    done
  done
done
printf '%-16s %10s %10s %8s %10s %10s %8s\n' bake "old ms" "new ms" "new/old" \
  "old cpu s" "new cpu s" "new/old"
for b in "${bakes[@]}"; do
  name=${b%%|*}
  o=$(median "${times[old $name]}") n=$(median "${times[new $name]}")
  oc=$(median "${cpus[old $name]}") nc=$(median "${cpus[new $name]}")
  printf '%-16s %10s %10s %7.2fx %10s %10s %7.2fx\n' "$name" "$o" "$n" "$(echo "$n / $o" | bc -l)" \
    "$oc" "$nc" "$(echo "$nc / $oc" | bc -l)"
done
