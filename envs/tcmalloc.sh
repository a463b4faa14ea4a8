#!/usr/bin/env bash
# gperftools' tcmalloc, which every `orbsfm` command and `make test` start under where it is
# installed (orbsfm/cli/allocator.py: the same numbers, 0.93x a training step's time).
# Installs Debian's libtcmalloc-minimal4 when it is missing and this is root with apt-get;
# anywhere else it says so and leaves glibc's malloc. Never fails: the library is optional.
set -uo pipefail

python=${1:-python3}
if [ -n "$("$python" -c 'from orbsfm.cli.allocator import find_tcmalloc; print(find_tcmalloc() or "")')" ]; then
    exit 0
fi
if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null; then
    echo "tcmalloc: libtcmalloc_minimal.so.4 not found; glibc's malloc (slower, the same numbers)." \
         "Debian/Ubuntu: apt-get install libtcmalloc-minimal4; conda: gperftools" >&2
    exit 0
fi
echo "tcmalloc: installing libtcmalloc-minimal4 (apt-get)" >&2
export DEBIAN_FRONTEND=noninteractive
if ! apt-get install -y -qq --no-install-recommends libtcmalloc-minimal4 >/dev/null 2>&1; then
    apt-get update -qq >/dev/null 2>&1
    apt-get install -y -qq --no-install-recommends libtcmalloc-minimal4 >/dev/null 2>&1 \
        || echo "tcmalloc: apt-get could not install libtcmalloc-minimal4; glibc's malloc" >&2
fi
exit 0
