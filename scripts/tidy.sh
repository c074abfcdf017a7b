#!/usr/bin/env bash
# Runs clang-tidy (.clang-tidy at the root) over the project's sources, using build/compile_commands.json
# (configure first: scripts/build.sh). Arguments: files to check (default: every .cpp of src, backends, cli).
# About 20-40 min for the whole tree on 2 cores: run it before a release or on the files you changed.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -f build/compile_commands.json ] || { echo "tidy: build/compile_commands.json missing: run scripts/build.sh" >&2; exit 1; }
command -v clang-tidy >/dev/null || { echo "tidy: clang-tidy not found (apt-get install clang-tidy)" >&2; exit 1; }
if [ "$#" -gt 0 ]; then files=("$@"); else mapfile -t files < <(git ls-files 'src/*.cpp' 'backends/*.cpp' 'cli/*.cpp'); fi
status=0
for f in "${files[@]}"; do
  clang-tidy -p build --quiet "$f" 2>/dev/null || status=1
done
exit "$status"
