# Sourced by the scripts CI runs: `stage NAME COMMAND...` runs COMMAND, prints how long it took, and
# appends "NAME<TAB>seconds<TAB>exit status" to $SM_STAGES_FILE when it is set (.ci/run prints
# those rows as its table). Returns COMMAND's status.
stage() {
  local name=$1 start rc
  shift
  start=$(date +%s)
  set +e
  "$@"
  rc=$?
  set -e
  local took=$(( $(date +%s) - start ))
  echo "stage: $name ${took} s (exit $rc)"
  if [ -n "${SM_STAGES_FILE:-}" ]; then
    printf '%s\t%s\t%s\n' "$name" "$took" "$rc" >>"$SM_STAGES_FILE"
  fi
  return "$rc"
}
