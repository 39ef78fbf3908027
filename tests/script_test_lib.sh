# Sourced by the shell tests of scripts/ (tests/*_test.sh): strict mode, $src (the repository),
# $t (a temporary directory, removed at exit), fail MESSAGE (the test's name and MESSAGE on
# stderr, exit 1) and first_overlap FILE.
set -euo pipefail
src="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
t=$(mktemp -d)
trap 'rm -rf "$t"' EXIT
fail() { echo "$(basename "$0" .sh): $*" >&2; exit 1; }
# FILE: "start ..." and "end ..." lines logged by stand-ins that must run one at a time; the line
# number of the first start while another had not ended (empty when none overlapped).
first_overlap() { awk '$1 == "start" && open { print NR; exit } { open = $1 == "start" }' "$1"; }
