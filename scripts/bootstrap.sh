#!/usr/bin/env bash
# Idempotent set-up of everything the project needs on a fresh machine:
# system libraries for headless drawing (Mesa's EGL/llvmpipe for OpenGL, used
# by moderngl and by bpy; Mesa's lavapipe for Vulkan, which Blender 5.3 starts
# on) and one virtual environment per tested Blender:
#   .venv               Python 3.13  requirements.txt              bpy 5.3.1 + everything (what the project uses)
#   .venv-blender-5.2   Python 3.13  requirements-blender-5.2.txt  bpy 5.2.6 + what tests/blender's cases need
#   .venv-blender-5.0   Python 3.11  requirements-blender-5.0.txt  bpy 5.0.1 + what tests/blender's cases need
#   .venv-blender-4.5   Python 3.11  requirements-blender-4.5.txt  bpy 4.5.18 + the cases' needs + the numpy 1 leg
# Each is (re)installed only when its requirements file changed (a hash stamp
# inside it), so re-running does nothing when everything is in place.
#   bash scripts/bootstrap.sh                    the default Blenders (4.5, 5.0, 5.2, 5.3)
#   ADF_BLENDER=5.3 bash scripts/bootstrap.sh    .venv only (ADF_BLENDER: the tested Blenders, e.g. 4.5,5.3;
#                                                .venv is always made: lint and pytest run in it)
# Python 3.11 and 3.13 are looked for on PATH (python3.11, python3.13, python3)
# and in pyenv's versions; PYTHON311 / PYTHON313 name one explicitly. A missing
# one stops the bootstrap with how to get it: it never silently tests fewer Blenders.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

apt_packages=(libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libglx-mesa0 libxi6 libxrender1 libxkbcommon0 libsm6
              libxxf86vm1 libxfixes3 libvulkan1 mesa-vulkan-drivers)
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

blenders=",${ADF_BLENDER:-4.5,5.0,5.2,5.3},"

# find_python X.Y: an interpreter of Python X.Y (PYTHONXY, PATH, then pyenv's versions), or a message and exit 1.
find_python() {
  local want="$1" var="PYTHON${1/./}" candidate
  local -a candidates=()
  [[ -n "${!var:-}" ]] && candidates+=("${!var}")
  candidates+=("python$want" python3)
  if command -v pyenv >/dev/null; then
    local pyenv_root
    pyenv_root="$(pyenv root 2>/dev/null || true)"
    # newest patch release first
    while IFS= read -r candidate; do candidates+=("$candidate"); done < <(
      ls -d "$pyenv_root"/versions/"$want".*/bin/python"$want" 2>/dev/null | sort -V -r)
  fi
  for candidate in "${candidates[@]}"; do
    if command -v "$candidate" >/dev/null 2>&1 &&
       "$candidate" -c "import sys; sys.exit(sys.version_info[:2] != tuple(map(int, '$want'.split('.'))))" 2>/dev/null; then
      command -v "$candidate"; return 0
    fi
  done
  cat >&2 <<EOF
bootstrap: Python $want is required and was not found (looked for \$$var, python$want and python3 on PATH,
and pyenv's versions). $2
Get it with one of:
  pyenv install $want          (pyenv: the Python version manager; then re-run this script)
  apt-get install python$want-venv      (where your distribution packages it)
or point $var at an interpreter. The tests never run on fewer Blenders than asked.
EOF
  exit 1
}

# make_venv DIR PYTHON REQUIREMENTS: DIR holds exactly REQUIREMENTS' pins (installed when the file changed).
make_venv() {
  local venv="$1" python="$2" requirements="$3" stamp want have
  if [[ -x "$venv/bin/python" ]]; then
    have="$("$venv/bin/python" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
    if [[ "$have" != "$("$python" -c 'import sys; print("%d.%d" % sys.version_info[:2])')" ]]; then
      echo "bootstrap: $venv is Python $have; making it anew" >&2
      rm -rf "$venv"
    fi
  fi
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

py313="$(find_python 3.13 "bpy 5.1-5.3 (the main environment, Blender 5.2 LTS and 5.3) are cp313 wheels.")"
make_venv .venv "$py313" requirements.txt
if [[ "$blenders" == *,5.2,* ]]; then
  make_venv .venv-blender-5.2 "$py313" requirements-blender-5.2.txt
fi
if [[ "$blenders" == *,4.5,* || "$blenders" == *,5.0,* ]]; then
  py311="$(find_python 3.11 "bpy 4.5 LTS and 5.0 are cp311 wheels.")"
  [[ "$blenders" == *,4.5,* ]] && make_venv .venv-blender-4.5 "$py311" requirements-blender-4.5.txt
  [[ "$blenders" == *,5.0,* ]] && make_venv .venv-blender-5.0 "$py311" requirements-blender-5.0.txt
fi
exit 0
