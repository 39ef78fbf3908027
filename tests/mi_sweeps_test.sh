#!/usr/bin/env bash
# scripts/mi-sweeps.sh with a stand-in binary: the six sweeps (d, a, e on cheetah and walker) run
# once each, two at a time; a rerun skips the shipped ones; two started at once train each sweep
# once (the second waits for the first); bad arguments exit 2 with one line. Exit 0 when all hold,
# 1 with the first failed check named.
source "$(dirname "${BASH_SOURCE[0]}")/script_test_lib.sh"
mkdir -p "$t/scripts" && cp "$src/scripts/mi-sweeps.sh" "$t/scripts/"
# The stand-in mi: logs the start and end of its sweep, takes 0.2 s and writes OUT/mi-ENV-VARY.csv.
cat >"$t/fake" <<'FAKE'
#!/usr/bin/env bash
log=$(dirname "$0")/events
env= vary= out=
while (($#)); do case $1 in --env) env=$2; shift ;; --vary) vary=$2; shift ;; --out) out=$2; shift ;; esac; shift; done
echo "start $env-$vary" >>"$log"; sleep 0.2
echo "gap,mi" >"$out/mi-$env-$vary.csv"
echo "end $env-$vary" >>"$log"
FAKE
chmod +x "$t/fake"
cd "$t"
# At most how many sweeps ran at once, by the events log.
most() { awk '$1 == "start" { n++; if (n > m) m = n } $1 == "end" { n-- } END { print m + 0 }' events; }
scripts/mi-sweeps.sh "$t/fake" 4000 out >log 2>&1 || { cat log >&2; fail "the first run exited non-zero"; }
[[ $(grep -c '^start' events) == 6 && $(grep '^start' events | sort -u | wc -l) == 6 ]] || fail "expected six distinct sweeps, got: $(grep '^start' events | tr '\n' ' ')"
[[ $(most) == 2 ]] || fail "the sweeps ran $(most) at a time, not two"
for e in cheetah walker; do for v in d a e; do [[ -f out/mi-$e-$v.csv ]] || fail "out/mi-$e-$v.csv was not written"; done; done
: >events
scripts/mi-sweeps.sh "$t/fake" 4000 out >log 2>&1 || { cat log >&2; fail "the rerun exited non-zero"; }
[[ ! -s events ]] || fail "a shipped sweep ran again: $(head -1 events)"
# Two at once into a new OUT.
scripts/mi-sweeps.sh "$t/fake" 4000 out2 >log2a 2>&1 & first=$!
scripts/mi-sweeps.sh "$t/fake" 4000 out2 >log2b 2>&1 || { cat log2b >&2; fail "the second of two at once exited non-zero"; }
wait $first || { cat log2a >&2; fail "the first of two at once exited non-zero"; }
[[ $(grep -c '^start' events) == 6 && $(most) == 2 ]] ||
  fail "two at once ran $(grep -c '^start' events) sweeps (not 6), up to $(most) at a time (not 2)"
set +e
out=$(scripts/mi-sweeps.sh "$t/fake" 0 out3 2>err); rc=$?
set -e
[[ $rc == 2 && -z $out && $(wc -l <err) == 1 ]] || fail "MINE_STEPS 0 gave exit $rc, stderr '$(cat err)'"
echo "mi_sweeps_test: all checks hold"
