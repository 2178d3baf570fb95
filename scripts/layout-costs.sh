#!/bin/bash
# What each layout and container costs per megapixel: bakes INPUT with LEANBAKE in every
# configuration, ROUNDS rounds with the configurations alternating (this VM's speed drifts
# between phases, docs/BENCHMARKS.md), and prints each one's median wall time, median CPU
# time (user + system: what the disk's phases do not move), ms per MPix, output size and
# median peak resident memory (GNU time's %M), with time, CPU and memory as ratios to the
# default bake's (the first configuration) in the same run.
#
#   [ONLY=REGEX] scripts/layout-costs.sh LEANBAKE INPUT [ROUNDS] [WORKDIR]
set -u
. "$(dirname "$(realpath "$0")")/lib.sh"
bin=$(realpath "$1") input=$(realpath "$2") rounds=${3:-5}
work=${4:-$(mktemp -d)}
mkdir -p "$work" && cd "$work" || exit 2
configs=(
  "lean dds rgba16f|-o a.dds b.dds"
  "lean ktx2 rgba16f|-o a.ktx2 b.ktx2"
  "lean dds rgba8|--format rgba8 -o a.dds b.dds"
  "lean dds rgba16|--format rgba16 -o a.dds b.dds"
  "lean ktx2 rgba16f zstd 3|--zstd 3 -o a.ktx2 b.ktx2"
  "lean ktx2 rgba16f zstd 9|--zstd 9 -o a.ktx2 b.ktx2"
  "lean exr rgba16f|-o a.exr b.exr"
  "lean exr rgba16f piz|--exr-compression piz -o a.exr b.exr"
  "lean exr rgba16f rle|--exr-compression rle -o a.exr b.exr"
  "lean exr rgba16f none|--exr-compression none -o a.exr b.exr"
  "roughness dds rgba16f|--layout roughness --base-roughness 0.4 -o a.dds b.dds"
  "roughness dds rgba8|--layout roughness --base-roughness 0.4 --format rgba8 -o a.dds b.dds"
  "roughness ktx2 rgba8 zstd 3|--layout roughness --base-roughness 0.4 --format rgba8 --zstd 3 -o a.ktx2 b.ktx2"
  "roughness dds bc|--layout roughness --base-roughness 0.4 --format bc -o a.dds b.dds"
  "roughness ktx2 bc zstd 3|--layout roughness --base-roughness 0.4 --format bc --zstd 3 -o a.ktx2 b.ktx2"
  "clean dds rgba16f|--layout clean -o a.dds"
  "clean ktx2 rgba16f zstd 3|--layout clean --zstd 3 -o a.ktx2"
  "clean exr rgba16f|--layout clean -o a.exr"
  "clean dds bc|--layout clean --format bc -o a.dds"
)
# ONLY=regex keeps the configurations whose names match (the default bake always stays:
# every ratio is against it).
if [ -n "${ONLY:-}" ]; then
  kept=("${configs[0]}")
  for c in "${configs[@]:1}"; do [[ ${c%%|*} =~ $ONLY ]] && kept+=("$c"); done
  configs=("${kept[@]}")
fi
mpix=$(python3 -c "
import struct,sys
d=open(sys.argv[1],'rb').read(24)
w,h=struct.unpack('>II',d[16:24]); print(w*h/1e6)" "$input")
declare -A times cpus sizes peaks
command -v /usr/bin/time >/dev/null || { echo "needs GNU time (apt-get install time)" >&2; exit 2; }
for ((r = 0; r < rounds; r++)); do
  for c in "${configs[@]}"; do
    name=${c%%|*} args=${c#*|}
    rm -f a.* b.*
    t0=$(date +%s%N)
    # No memory budget: the script measures what a bake takes (at 8192^2 the default budget
    # refuses the layouts that are not streamed), it does not guard against it.
    # shellcheck disable=SC2086
    /usr/bin/time -o peak.txt -f '%M %U %S' "$bin" -q "$input" --assume-linear --max-memory 1048576 $args || exit 1
    t1=$(date +%s%N)
    times[$name]+="$(((t1 - t0) / 1000000)) "
    read -r peak user sys <peak.txt
    peaks[$name]+="$peak "
    cpus[$name]+="$(echo "$user + $sys" | bc) "
    # Every texture and sidecar written (a one-texture layout has no b.*).
    sizes[$name]=$(stat -c %s a.* b.* 2>/dev/null | paste -sd+ | bc)
  done
done
first=${configs[0]%%|*}
t_ref=$(median "${times[$first]}") m_ref=$(median "${peaks[$first]}") c_ref=$(median "${cpus[$first]}")
printf '%-32s %10s %7s %7s %7s %10s %12s %9s %7s\n' configuration "median ms" "time" "cpu s" "cpu" \
  "ms/MPix" "MB written" "peak MiB" "memory"
for c in "${configs[@]}"; do
  name=${c%%|*}
  med=$(median "${times[$name]}") peak=$(median "${peaks[$name]}") cpu=$(median "${cpus[$name]}")
  printf '%-32s %10s %6.2fx %7.2f %6.2fx %10.1f %12.1f %9d %6.2fx\n' "$name" "$med" \
    "$(echo "$med / $t_ref" | bc -l)" "$cpu" "$(echo "$cpu / $c_ref" | bc -l)" \
    "$(echo "$med / $mpix" | bc -l)" "$(echo "${sizes[$name]} / 1000000" | bc -l)" "$((peak / 1024))" \
    "$(echo "$peak / $m_ref" | bc -l)"
done
