# Shared by the recipes (source it after setting OUT): each stage timed into $OUT/wall_times.tsv, and trainings
# that keep a finished run folder and resume an interrupted one.

# each stage's start, end and seconds, appended to $OUT/wall_times.tsv (a rerun appends the stages it redoes)
timed() {
  local name=$1; shift
  local started; started=$(date -u +%FT%TZ)
  local t0=$SECONDS
  "$@"
  mkdir -p "$OUT"
  [ -f "$OUT/wall_times.tsv" ] || printf 'stage\tstarted\tended\tseconds\n' > "$OUT/wall_times.tsv"
  printf '%s\t%s\t%s\t%d\n' "$name" "$started" "$(date -u +%FT%TZ)" $((SECONDS - t0)) >> "$OUT/wall_times.tsv"
}
train() {  # a finished run folder is kept; an interrupted one resumes
  local out=$1; shift
  if [ -d "$out/model" ]; then "$@" --out "$out" --resume; else "$@" --out "$out"; fi
}
