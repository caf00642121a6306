#!/usr/bin/env bash
# Installs the shipped bridges (TextWorld, BabyAI): a virtual environment with their pinned
# PyPI packages, and a bridges.toml in the user's configuration directory that registers them.
#   bridges/install.sh            venv in ~/.local/share/infoseeker/venv-bridges
# An existing bridges.toml is kept; the entries to add to it are printed instead.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="${INFOSEEKER_BRIDGES_VENV:-${XDG_DATA_HOME:-$HOME/.local/share}/infoseeker/venv-bridges}"
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --upgrade pip
"$venv/bin/pip" install --quiet -r "$here/textworld/requirements.txt" -r "$here/babyai/requirements.txt"
entries="$(cat <<END
[[bridge]]
name = "textworld"
command = ["$venv/bin/python", "$here/textworld/bridge.py"]
step_timeout = 30

[[bridge]]
name = "babyai"
command = ["$venv/bin/python", "$here/babyai/bridge.py"]
END
)"
config="${XDG_CONFIG_HOME:-$HOME/.config}/infoseeker"
file="$config/bridges.toml"
if [ -e "$file" ]; then
  echo "$file exists and is kept; add these entries to it:"
  echo
  echo "$entries"
else
  mkdir -p "$config"
  printf '%s\n' "$entries" > "$file"
  echo "Registered textworld and babyai in $file; 'infoseeker list tasks' shows their tasks."
fi
