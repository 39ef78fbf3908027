#!/usr/bin/env bash
# Side-by-side speed of two sensorbench binaries (e.g. a pinned older commit and this build):
# `bench-train --json` alternately, old then new, REPS times, same arguments, one thread each.
# Appends every run to OUT/pairs.jsonl (with the binary's label) and writes OUT/pairs.csv, the
# medians per label of the iteration, its phases and act_ms, and the new/old speed-up ratios.
#   scripts/bench-pair.sh OLD_BIN OLD_LABEL NEW_BIN NEW_LABEL OUT REPS -- ARGS... [--old ARGS...] [--new ARGS...]
# ARGS go to both; those after --old only to the old binary, after --new only to the new one
# (e.g. a preset file of the old commit, or --set lines that make the new one do the old work).
set -euo pipefail
(($# >= 7)) || { echo "usage: $0 OLD_BIN OLD_LABEL NEW_BIN NEW_LABEL OUT REPS -- ARGS..." >&2; exit 2; }
old=$1 old_label=$2 new=$3 new_label=$4 out=$5 reps=$6
shift 6
[[ $1 == -- ]] || { echo "bench-pair: expected -- before the bench-train arguments" >&2; exit 2; }
shift
common=() old_args=() new_args=() dest=common
for a in "$@"; do
  case $a in
    --old) dest=old_args ;;
    --new) dest=new_args ;;
    *) eval "$dest+=(\"\$a\")" ;;
  esac
done
for b in "$old" "$new"; do [[ -x $b ]] || { echo "bench-pair: '$b' is not an executable" >&2; exit 2; }; done
[[ $reps =~ ^[1-9][0-9]*$ ]] || { echo "bench-pair: REPS must be a positive integer" >&2; exit 2; }
mkdir -p "$out"
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}
tag="${common[*]}"
for ((r = 1; r <= reps; ++r)); do
  for side in old new; do
    if [[ $side == old ]]; then bin=$old label=$old_label extra=("${old_args[@]}"); else bin=$new label=$new_label extra=("${new_args[@]}"); fi
    line=$("$bin" bench-train "${common[@]}" "${extra[@]}" --json | tail -n 1)
    echo "{\"label\":\"$label\",\"rep\":$r,\"args\":\"$tag ${extra[*]}\",\"result\":$line}" >>"$out/pairs.jsonl"
    echo "$label rep $r: $(grep -o '"ms_per_iteration":[0-9.e+-]*' <<<"$line")" >&2
  done
done
# Medians over this call's runs (the last 2*REPS lines of pairs.jsonl).
fields="ms_per_iteration world_model_ms discriminator_ms actor_critic_ms act_ms"
tmp=$(mktemp)
tail -n $((2 * reps)) "$out/pairs.jsonl" >"$tmp"
median() {  # label field
  grep "\"label\":\"$1\"" "$tmp" | grep -o "\"$2\":[0-9.e+-]*" | cut -d: -f2 | sort -g |
    awk '{v[NR]=$1} END {if (NR == 0) print "nan"; else if (NR % 2) print v[(NR+1)/2]; else print (v[NR/2]+v[NR/2+1])/2}'
}
[[ -f $out/pairs.csv ]] || echo "args,field,old,old_median,new,new_median,speedup,reps" >"$out/pairs.csv"
for f in $fields; do
  o=$(median "$old_label" "$f") n=$(median "$new_label" "$f")
  s=$(awk -v o="$o" -v n="$n" 'BEGIN {if (o == "nan" || n == "nan" || n == 0) print "nan"; else printf "%.3f", o / n}')
  echo "\"$tag\",$f,$old_label,$o,$new_label,$n,$s,$reps" >>"$out/pairs.csv"
done
rm -f "$tmp"
tail -n 5 "$out/pairs.csv"
