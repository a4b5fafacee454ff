#!/usr/bin/env bash
# Idempotent set-up of everything the project needs on a fresh machine:
# system libraries for headless OpenGL (Mesa EGL/llvmpipe, used by moderngl
# and by the bpy module's GPU backend) and one Python 3.11 virtual
# environment per tested Blender:
#   .venv               requirements.txt              bpy 5.0.1 + everything (what the project uses)
#   .venv-blender-4.5   requirements-blender-4.5.txt  bpy 4.5.17 + what tests/blender's cases need
# Each is (re)installed only when its requirements file changed (a hash stamp
# inside it), so re-running does nothing when everything is in place.
#   bash scripts/bootstrap.sh            both
#   ADF_BLENDER=5.0 bash scripts/bootstrap.sh    .venv only (ADF_BLENDER: the tested Blenders, e.g. 4.5,5.0;
#                                                .venv is always made: lint and pytest run in it)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

apt_packages=(libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libglx-mesa0 libxi6 libxrender1 libxkbcommon0 libsm6 libxxf86vm1 libxfixes3)
missing=()
for p in "${apt_packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "bootstrap: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq "${missing[@]}" >/dev/null
fi

python="${PYTHON:-}"
if [[ -z "$python" ]]; then
  for candidate in python3.11 python3; do
    if command -v "$candidate" >/dev/null && "$candidate" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
      python="$candidate"; break
    fi
  done
fi
[[ -n "$python" ]] || { echo "bootstrap: Python 3.11 is required (bpy 5.0.1 wheels are cp311)" >&2; exit 1; }

# make_venv DIR REQUIREMENTS: DIR holds exactly REQUIREMENTS' pins (installed when the file changed).
make_venv() {
  local venv="$1" requirements="$2" stamp want
  if [[ ! -x "$venv/bin/python" ]]; then
    "$python" -m venv "$venv"
  fi
  stamp="$venv/.requirements.sha256"
  want="$(sha256sum "$requirements" | cut -d' ' -f1)"
  if [[ ! -f "$stamp" || "$(cat "$stamp")" != "$want" ]]; then
    echo "bootstrap: installing $requirements into $venv (the first run downloads bpy, about 400 MB)" >&2
    "$venv/bin/python" -m pip install -q --upgrade pip >/dev/null
    "$venv/bin/python" -m pip install -q -r "$requirements"
    echo "$want" > "$stamp"
  fi
}

make_venv .venv requirements.txt
if [[ ",${ADF_BLENDER:-4.5,5.0}," == *,4.5,* ]]; then
  make_venv .venv-blender-4.5 requirements-blender-4.5.txt
fi
