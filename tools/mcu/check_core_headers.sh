#!/usr/bin/env bash
# The control cores include no OS header (docs/mcu.md): only these C library headers are
# allowed in firmware/{wbc,joint,can,command,common} and the WBC board (wbc_board.[ch]; its
# text renderer wbc_board_text.c is for hosted ports). Run by `make lint`.
set -euo pipefail
cd "$(dirname "$0")/../.."
allowed='^(stdint|stddef|stdbool|string|math|float|limits)\.h$'
bad=0
while IFS=: read -r file line inc; do
  h=$(sed -E 's/.*<([^>]+)>.*/\1/' <<<"$inc")
  if ! [[ $h =~ $allowed ]]; then
    echo "check-core-headers: $file:$line includes <$h> (cores: only stdint/stddef/stdbool/string/math/float/limits)" >&2
    bad=1
  fi
done < <(grep -n '^[[:space:]]*#[[:space:]]*include[[:space:]]*<' firmware/wbc/*.[ch] firmware/joint/*.[ch] \
  firmware/can/*.[ch] firmware/command/*.[ch] firmware/common/*.[ch] firmware/wbc_board/wbc_board.[ch] || true)
((bad == 0)) && echo "check-core-headers: firmware/{wbc,joint,can,command,common}, wbc_board: no OS header"
exit $bad
