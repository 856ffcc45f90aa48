#!/usr/bin/env bash
# Runs bench-harness/splash/run.py (SPlisHSPlasH dam-break timing) with the venv from setup.sh,
# the system libGL.so.1 preloaded (the wheel's bundled GL dispatch library crashes on import without it)
# and OMP_NUM_THREADS taken from --threads (default 2). All arguments go to run.py.
# (plate.py, the block onto a thin plate with volume maps, sets both itself: run it with target/splash-venv/bin/python.)
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
python="$root/target/splash-venv/bin/python"
if [ ! -x "$python" ]; then
    echo "run.sh: no venv at target/splash-venv; run bench-harness/splash/setup.sh first" >&2
    exit 1
fi

libgl=""
for d in /lib/x86_64-linux-gnu /usr/lib/x86_64-linux-gnu /usr/lib64 /usr/lib; do
    if [ -e "$d/libGL.so.1" ]; then libgl="$d/libGL.so.1"; break; fi
done
if [ -z "$libgl" ]; then
    libgl="$(ldconfig -p | awk '/libGL\.so\.1 / {print $NF; exit}')"
fi
if [ -z "$libgl" ]; then
    echo "run.sh: libGL.so.1 not found; on Debian: apt-get install -y libgl1" >&2
    exit 1
fi

threads=2
prev=""
for a in "$@"; do
    case "$a" in
        --threads=*) threads="${a#--threads=}" ;;
    esac
    if [ "$prev" = "--threads" ]; then threads="$a"; fi
    prev="$a"
done

export LD_PRELOAD="$libgl${LD_PRELOAD:+:$LD_PRELOAD}"
export OMP_NUM_THREADS="$threads"
exec "$python" "$here/run.py" "$@"
