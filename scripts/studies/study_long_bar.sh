#!/usr/bin/env bash
# Work–precision on the long prenotched bar (configs/long_bar.toml), where PD
# is a tenth of the volume: coupled (the default method), pure PD of the whole
# bar (lattice FFT CG; configs/pd_long_bar.toml, the same end data as volume
# constraints) and pure FE (configs/fe_long_bar.toml, no notch, the coupled
# run's FE mesh with the hole filled), at the
# lattice spacings given (δ = 3h, partial volumes). Errors against the finest
# pure-PD run, at the PD points of the coupled region, split into near the
# notch (|x| < 2) and far from it (2 < |x| < 5); plus the two models' own
# difference without the notch (whole PD against whole FE, same points).
#   scripts/studies/study_long_bar.sh [--out DIR] [--h "0.5 0.3333333333333333 0.25"] [--coupled SCENE]
# --out: default runs/long-bar-DATE.
# --coupled: another coupled scene of the same bar (default configs/long_bar.toml;
# configs/long_bar_q2.toml has quadratic FE of fixed size); its [pd] lines
# follow h, its FE mesh is taken as it is unless it has the default's divisions.
# Writes DIR/long_bar.csv and DIR/long_bar.md. Opt-in: minutes to an hour.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
out=""
levels="0.5 0.3333333333333333 0.25"
coupled_scene=$root/configs/long_bar.toml
study_parse_options "out=out h=levels coupled=coupled_scene" study_positional_out "$@"
coupled_scene=$(realpath "$coupled_scene")
out=${out:-$root/runs/long-bar-$(date +%Y%m%d-%H%M%S)}
mkdir -p "$out"
obm="$obm"
echo "level,h,case,wall_s,peak_rss_kib,forward_solves" >"$out/runs.csv"

timed() {  # level h case scene
  local run="$out/$3-$1"
  /usr/bin/time -f "%e %M" -o "$run.time" "$obm" run "$4" --out "$run" >"$run.console" 2>&1 \
    || { echo "$3 at h=$2 failed: $(tail -n 2 "$run.console")" >&2; exit 1; }
  local solves=""
  [[ -f $run/history.csv ]] && solves=$(tail -n 1 "$run/history.csv" | awk -F, '{print $(NF-2)}')
  read -r wall rss <"$run.time"
  echo "$1,$2,$3,$wall,$rss,$solves" >>"$out/runs.csv"
  echo "h=$2 $3: ${wall} s, peak ${rss} KiB: $(tail -n 1 "$run.console")"
}

level=0
for h in $levels; do
  level=$((level + 1))
  delta=$($python -c "print(repr(3 * $h))")
  n=$($python -c "print(round(1 / $h))")
  edit="s/^spacing = .*/spacing = $h/; s/^horizon = .*/horizon = $delta/; s/^size = .*/size = $h/"
  sed "$edit" "$root/configs/pd_long_bar.toml" >"$out/pd-$level.toml"
  # Without the notch: the models' own difference.
  sed "$edit; /^\[\[pd.bond_filters\]\]/,/^edge_b/d" "$root/configs/pd_long_bar.toml" >"$out/pd_nonotch-$level.toml"
  sed "$edit; s/divisions = \[32, 24, 12\]/divisions = [$(((21 * n + 1) / 2)), $((8 * n)), $((4 * n))]/; s/divisions = \[48, 24, 12\]/divisions = [$((16 * n)), $((8 * n)), $((4 * n))]/" \
    "$root/configs/fe_long_bar.toml" >"$out/fe-$level.toml"
  sed "$edit; s/divisions = \[32, 24, 12\]/divisions = [$(((21 * n + 1) / 2)), $((8 * n)), $((4 * n))]/; s/divisions = \[18, 24, 12\]/divisions = [$((6 * n)), $((8 * n)), $((4 * n))]/" \
    "$coupled_scene" >"$out/coupled-$level.toml"
  timed "$level" "$h" pure_pd "$out/pd-$level.toml"
  timed "$level" "$h" pure_pd_nonotch "$out/pd_nonotch-$level.toml"
  timed "$level" "$h" pure_fe "$out/fe-$level.toml"
  timed "$level" "$h" coupled "$out/coupled-$level.toml"
done
$python "$studies/long_bar_table.py" --out "$out" --levels "$level"
