#!/usr/bin/env bash
# Static allocation rule (docs/architecture.md "Memory policy"): no object built from
# firmware/ may reference the heap allocator. Checked on the undefined symbols (nm -u).
set -euo pipefail
bad=0
for o in "$@"; do
  syms=$(nm -u "$o" | awk '{print $2}' | grep -xE 'malloc|calloc|realloc|free|aligned_alloc|posix_memalign|strdup|strndup' || true)
  if [[ -n $syms ]]; then
    echo "check-static: $o references: $(echo $syms)" >&2
    bad=1
  fi
done
if ((bad)); then
  echo "check-static: FAILED: firmware must not allocate from the heap" >&2
  exit 1
fi
echo "check-static: $# firmware objects, no heap references"
