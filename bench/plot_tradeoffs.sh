#!/usr/bin/env bash
# Plots bench_tradeoffs' CSV: error against time per knob (the Pareto view), PNG for docs/.
# Usage: bench/plot_tradeoffs.sh tradeoffs.csv docs/images   (needs gnuplot: apt-get install gnuplot-nox)
set -euo pipefail
csv="$1"; out="${2:-docs/images}"
mkdir -p "$out"
scene=$(awk -F, 'NR==2{print $1}' "$csv")
knobs=$(awk -F, 'NR>1{print $2}' "$csv" | awk '!seen[$0]++')
plot=""
i=1
tmp=$(mktemp -d)
while IFS= read -r knob; do
  awk -F, -v k="$knob" 'NR>1 && $2==k {print $4, $5, $3}' "$csv" > "$tmp/$i.dat"
  plot+="'$tmp/$i.dat' using 1:2 with linespoints title '$knob', '$tmp/$i.dat' using 1:2:3 with labels offset 0.8,0.6 font ',7' notitle, "
  i=$((i + 1))
done <<< "$knobs"
gnuplot <<GP
set terminal png size 1000,640 noenhanced
set output '$out/tradeoffs_${scene}.png'
set title 'lisar: beta0 RMSE against the reference vs. chain time ($scene)'
set xlabel 'chain time (s)'
set ylabel 'RMSE of beta0 (dB)'
set key outside right
set grid
plot ${plot%, }
GP
echo "wrote $out/tradeoffs_${scene}.png"
# Exact against plane-wave geometry: RMSE against the predicted wavefront error d^2/2R.
geo="${csv%.csv}_geometry.csv"
geoPng="tradeoffs_geometry.png"  # the synthetic city's (linked from docs/TRADEOFFS.md)
[[ "$scene" == synthetic ]] || geoPng="tradeoffs_geometry_${scene}.png"
if [[ -f "$geo" ]]; then
  plot=""
  for extent in $(awk -F, 'NR>1{print $1}' "$geo" | awk '!seen[$0]++'); do
    awk -F, -v e="$extent" 'NR>1 && $1==e {print $5, $10, $2/1000 "km/" $3}' "$geo" | sort -g > "$tmp/geo_$extent.dat"
    plot+="'$tmp/geo_$extent.dat' using 1:2 with points pt 7 title '${extent} m scene', '$tmp/geo_$extent.dat' using 1:2:3 with labels offset 0.8,0.6 font ',7' notitle, "
  done
  gnuplot <<GP
set terminal png size 900,560 noenhanced
set output '$out/$geoPng'
set title 'lisar: plane wave against exact geometry ($scene, airborne tracks)'
set xlabel 'predicted plane-wave error d^2/2R (range pixels)'
set ylabel 'RMSE of beta0 (dB)'
set logscale x
set key top left
set grid
plot ${plot%, }
GP
  echo "wrote $out/$geoPng"
fi
rm -rf "$tmp"
