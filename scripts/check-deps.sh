#!/usr/bin/env bash
# Fails (exit 1) when a module's source or public header includes a header of a module it may not
# depend on (docs/DESIGN.md section 1; the same order as the DEPS lists of the CMake modules). The
# CMake libraries link only what they may; this checks the #include lines, which one include root
# cannot stop.
set -euo pipefail
cd "$(dirname "$0")/.."
declare -A allowed=(
  [core]="core"
  [robot]="core robot"
  [perception]="core perception"
  [planning]="core perception planning"
  [grasp]="core perception grasp"
  [eval]="core perception eval"
  [calib]="core calib"
  [sim]="core sim"
  [records]="core records"
  [physics]="core robot sim records eval physics"
  [backends]="core robot sim records physics backends"
  [replay_io]="core perception planning calib sim replay"
  [loop]="core robot perception planning grasp eval calib sim records physics replay loop"
  [experiment]="core robot perception planning grasp eval calib sim records physics replay loop experiment"
  [replay]="core robot perception planning grasp eval calib sim records physics replay loop"
)
# The module of a file: its folder, with replay split into replay_io (below the loop) and replay.
module_of() {
  local f="$1" m
  case "$f" in
    backends/*) echo backends; return ;;
    src/replay/image_codec.cpp | src/replay/json_util.* | src/replay/recording.cpp | \
      include/nbvgrasp/replay/image_codec.hpp | include/nbvgrasp/replay/recording.hpp)
      echo replay_io; return ;;
  esac
  m="${f#src/}"
  m="${m#include/nbvgrasp/}"
  echo "${m%%/*}"
}
bad=0
while IFS= read -r f; do
  m="$(module_of "$f")"
  [ -n "${allowed[$m]+x}" ] || continue
  while IFS= read -r inc; do
    dep="${inc%%/*}"
    if [ "$m" = replay_io ] && [ "$dep" = replay ]; then
      case "$inc" in replay/image_codec.hpp | replay/recording.hpp) ;; *)
        echo "check-deps: $f (replay_io) includes nbvgrasp/$inc (replay sits above the loop)" >&2
        bad=1 ;;
      esac
      continue
    fi
    case " ${allowed[$m]} " in
      *" $dep "*) ;;
      *) echo "check-deps: $f ($m) includes nbvgrasp/$inc" >&2; bad=1 ;;
    esac
  done < <(sed -n 's|^#include "nbvgrasp/\([^"]*\)".*|\1|p' "$f")
done < <(git ls-files 'src/*.cpp' 'src/*.hpp' 'include/nbvgrasp/*.hpp' 'backends/*.cpp' 'backends/*.hpp')
[ "$bad" -eq 0 ] && echo "check-deps: every module includes only what it may"
exit "$bad"
