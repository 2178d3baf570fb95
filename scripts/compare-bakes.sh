#!/bin/bash
# Bake the same inputs with two leanbake binaries and compare every output byte for byte
# (every texture, the sidecar, stderr and the exit code), in every layout, format and
# container. For refactors that promise "no behaviour change": build the old commit's binary in a worktree first.
#
#   scripts/compare-bakes.sh OLD_LEANBAKE NEW_LEANBAKE BAKE_SPEED_BENCH_BINARY [WORKDIR]
#
# The bench binary (target/release/deps/bake_speed-*) generates the synthetic maps
# (`--make-png`); the real maps come from ../shared/data when it is there. Exit 1 on any
# difference.
#
# SIDECARS=skip leaves the sidecars out, for a change of their schema made on purpose (the
# texture bytes, stderr and exit codes must still match; tests/sidecar_schema.rs checks that
# the new sidecars hold the same bake as the old).
set -u
exclude=()
[ "${SIDECARS:-}" = skip ] && exclude=(--exclude='*.json')
old=$(realpath "$1") new=$(realpath "$2") bench=$(realpath "$3")
work=${4:-$(mktemp -d)}
data=$(dirname "$(realpath "$0")")/../../shared/data
mkdir -p "$work" && cd "$work" || exit 2
for size in 4096 1023 37 1; do
  [ -f "n$size.png" ] || "$bench" --make-png "$size" "n$size.png" >/dev/null
done
inputs=(n4096.png n1023.png n37.png n1.png)
for f in normal_maps/r_normal_map.png normal_maps/Ground054_1K-JPG_NormalGL.jpg \
  normal_maps/ninja_normal_16bit.png normal_maps/scifi_1_normal.png; do
  [ -f "$data/$f" ] && inputs+=("$data/$f")
done
bake() { # binary dir input ext1 ext2 options...
  local bin=$1 dir=$2 in=$3 e1=$4 e2=$5
  shift 5
  rm -rf "$dir" && mkdir -p "$dir"
  "$bin" -q "$in" -o "$dir/a.lean1.$e1" "$dir/a.lean2.$e2" "$@" 2>"$dir/stderr"
  echo $? >"$dir/rc"
}
fail=0 n=0
compare() { # what
  n=$((n + 1))
  diff -r ${exclude[@]+"${exclude[@]}"} old new >/dev/null || { echo "DIFFERS: $*"; fail=1; }
}
for in in "${inputs[@]}"; do
  for opts in "--format rgba16f" "--format rgba32f" "--format rgba16" "--format rgba8" \
    "--format rgba8 --scale 3" "--format rgba16 --scale 2 --precision f64" \
    "--format rgba16f --precision f64 --base-power 64"; do
    for ext in "dds dds" "exr exr" "dds exr"; do
      # The largest map only in the default format and container (it takes seconds a bake).
      [ "$in" = n4096.png ] && [ "$ext $opts" != "dds dds --format rgba16f" ] && continue
      # shellcheck disable=SC2086
      bake "$old" old "$in" $ext $opts --assume-linear
      # shellcheck disable=SC2086
      bake "$new" new "$in" $ext $opts --assume-linear
      compare "$in $opts $ext"
    done
  done
done
# The other layouts, on the odd and tiny maps and one real map (each map is its own
# roughness and ORM base: any image of the normal map's size is one).
bake_layout() { # binary dir input outputs... -- options...
  local bin=$1 dir=$2 in=$3
  shift 3
  local outs=()
  while [ "$1" != -- ]; do outs+=("$dir/$1"); shift; done
  shift
  rm -rf "$dir" && mkdir -p "$dir"
  "$bin" -q "$in" -o "${outs[@]}" "$@" 2>"$dir/stderr"
  echo $? >"$dir/rc"
}
for in in n1023.png n37.png n1.png "$data/normal_maps/r_normal_map.png"; do
  [ -f "$in" ] || continue
  base=$(realpath "$in")
  while IFS='|' read -r outs opts; do
    for side in old new; do
      bin=$old && [ $side = new ] && bin=$new
      # shellcheck disable=SC2086
      bake_layout "$bin" $side "$in" $outs -- ${opts//@/$base} --assume-linear
    done
    # Every entry of this matrix is meant to bake: a refusal would compare nothing.
    [ "$(cat old/rc)" = 0 ] || { echo "REFUSED: $in $outs $opts: $(cat old/stderr)"; fail=1; }
    compare "$in $outs $opts"
  done <<'MATRIX'
a.normal.dds a.roughness.dds|--layout roughness --base-roughness 0.4
a.normal.ktx2 a.roughness.ktx2|--layout roughness --base-roughness 0.4 --format bc --zstd 3
a.normal.dds a.roughness.dds|--layout roughness --roughness @ --format rgba8
a.normal.ktx2 a.orm.ktx2|--layout roughness --orm @ --format bc
a.normal.exr a.orm.exr|--layout roughness --orm @ --format rgba16f
a.clean.dds|--layout clean
a.clean.exr|--layout clean --format rgba32f --base-power 64
a.clean.dds|--layout clean --format bc
a.clean.ktx2|--layout clean --format bc --zstd 5
a.lean1.ktx2 a.lean2.ktx2|--format rgba16f
a.lean1.ktx2 a.lean2.ktx2|--format rgba8 --zstd 3
a.lean1.exr a.lean2.exr|--format rgba16f --exr-compression piz
a.lean1.ktx2 a.lean2.dds|--format rgba16
MATRIX
done
bump=$data/height_and_validation/r_bump_map.png
if [ -f "$bump" ]; then
  for opts in "--from-height" "--from-height --format rgba8"; do
    # shellcheck disable=SC2086
    bake "$old" old "$bump" dds dds $opts
    # shellcheck disable=SC2086
    bake "$new" new "$bump" dds dds $opts
    compare "$bump $opts"
  done
fi
echo "compared $n bakes: $([ $fail = 0 ] && echo identical || echo DIFFERENCES)"
exit $fail
