# Shared by the experiment scripts (sourced, never run on its own).

# copy_through_filter FROM TO: run TO gets copies of run FROM's stages ingest .. filter, so a variant
# that differs from sample on shares FROM's h_psi and verdicts. A stage already complete in TO is
# kept; a copy cut short is made again, whole, then moved into place.
copy_through_filter() {
  local from=$1 to=$2 stage
  mkdir -p "$to"
  for stage in ingest window hallucinate filter; do
    if [ ! -e "$to/$stage/_COMPLETE" ]; then
      rm -rf "${to:?}/$stage" "$to/.$stage.copy"
      cp -r "$from/$stage" "$to/.$stage.copy"
      mv "$to/.$stage.copy" "$to/$stage"
    fi
  done
}
