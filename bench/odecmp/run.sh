#!/bin/sh
# Reproduces results.tsv, refcheck.tsv, nscale.tsv, eig.txt (counts are deterministic;
# wall times: median of 3 runs in results.tsv, single runs in refcheck/nscale).
set -e
cd "$(dirname "$0")"
cargo build --release
B=./target/release/odecmp
rm -f reference-n*.txt   # recomputed: pfclab Rodas4 at rtol 1e-9, atol 1e-10
$B --reps 3 --cap 120 rodas4 dopri5 dop853 bdf tr_bdf2 esdirk34 bdf_sparse tr_bdf2_sparse esdirk34_sparse > results.tsv 2> results.log
$B --reps 3 --cap 120 --coloring bdf tr_bdf2 esdirk34 2>> results.log | tail -n +2 >> results.tsv
# cross-check of the reference with an independent method (Dop853, tight tolerances)
$B --reps 1 --rtol 1e-10 --rtol 1e-12 dop853 2>> results.log > refcheck.tsv
# spectrum of the closed-loop Jacobian along the trajectory
$B eig > eig.txt 2>> results.log
# extra: finer grids (n = 200, 400), rtol 1e-6, one run each
: > nscale.tsv
for n in 200 400; do
  echo "# n = $n" >> nscale.tsv
  ODECMP_N=$n $B --reps 1 --rtol 1e-6 rodas4 dopri5 dop853 esdirk34_sparse bdf_sparse 2>> results.log >> nscale.tsv
  ODECMP_N=$n $B eig 2>> results.log | tail -1 >> nscale.tsv
done
