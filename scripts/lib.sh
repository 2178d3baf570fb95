# Helpers the benchmark scripts share; sourced, not run.

# The median of whitespace-separated numbers, given as one argument or several (the lower
# one of an even count's middle two).
median() {
  # Unquoted on purpose: one "a b c" argument and three arguments split alike.
  # shellcheck disable=SC2068
  printf '%s\n' $@ | grep . | sort -n | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'
}
