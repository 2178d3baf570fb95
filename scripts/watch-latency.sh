#!/bin/bash
# Save-to-baked latency of watch mode: starts `LEANBAKE --watch INPUT`, saves INPUT ROUNDS
# times the way editors do (a temporary written, then renamed over it), and prints, per
# save and as medians, the time from the rename to the "baked" line and the bake's own time
# (the line's "in N ms"): their difference is what watch mode waits.
#
#   scripts/watch-latency.sh LEANBAKE INPUT [ROUNDS] [WORKDIR]
set -u
. "$(dirname "$(realpath "$0")")/lib.sh"
bin=$(realpath "$1") input=$(realpath "$2") rounds=${3:-7}
work=${4:-$(mktemp -d)}
mkdir -p "$work" && cd "$work" || exit 2
cp "$input" map.png
fifo=$work/lines
rm -f "$fifo" && mkfifo "$fifo"
"$bin" --watch map.png -o a.dds b.dds 2>"$fifo" &
pid=$!
exec 3<"$fifo"
trap 'kill -INT $pid 2>/dev/null; wait $pid 2>/dev/null' EXIT
# The first bake, then "watching".
until read -r -u 3 line && [[ $line == watching* ]]; do :; done
waits=() bakes=()
printf '%5s %12s %10s %10s\n' save "to baked ms" "bake ms" "wait ms"
for ((r = 1; r <= rounds; r++)); do
  cp map.png map.png.tmp
  sleep 0.5
  t0=$(date +%s%N)
  mv map.png.tmp map.png
  until read -r -u 3 line && [[ $line == baked* ]]; do :; done
  t1=$(date +%s%N)
  total=$(((t1 - t0) / 1000000))
  bake=$(echo "$line" | sed -E 's/.* in ([0-9.]+) ms$/\1/')
  wait=$(echo "$total - $bake" | bc)
  waits+=("$wait") bakes+=("$bake")
  printf '%5d %12d %10s %10s\n' "$r" "$total" "$bake" "$wait"
done
echo "median bake $(median "${bakes[@]}") ms, median wait beyond it $(median "${waits[@]}") ms"
