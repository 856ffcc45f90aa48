#!/usr/bin/env bash
# Installs the SPlisHSPlasH Python wheel into target/splash-venv for the WCSPH speed comparison (bench-harness/splash/run.sh).
# Not needed by any test. Usage: bash bench-harness/splash/setup.sh [PYTHON]
set -euo pipefail

# The release the comparison was measured with (and the numpy it pulled in); override to try another.
PYSPLISHSPLASH_VERSION="${PYSPLISHSPLASH_VERSION:-2.19.0}"
NUMPY_VERSION="${NUMPY_VERSION:-2.4.6}"

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="$root/target/splash-venv"
python="${1:-python3.11}"

if ! command -v "$python" >/dev/null 2>&1; then
    echo "setup.sh: $python not found (pass an interpreter, e.g. python3)" >&2
    exit 1
fi

# The wheel's bundled GL dispatch library needs the system libGL.so.1 (preloaded by run.sh).
if ! ldconfig -p | grep -q 'libGL.so.1 '; then
    echo "setup.sh: libGL.so.1 missing; on Debian install it with: apt-get install -y libgl1" >&2
    exit 1
fi

if [ ! -x "$venv/bin/python" ]; then
    "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet "pysplishsplash==$PYSPLISHSPLASH_VERSION" "numpy==$NUMPY_VERSION"

installed="$("$venv/bin/python" -m pip show pysplishsplash | sed -n 's/^Version: //p')"
echo "pysplishsplash $installed installed in $venv"
