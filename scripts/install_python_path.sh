#!/usr/bin/env bash
# Makes a plain `python3 -c "import granmps"` find the module of a build: writes granmps.pth,
# which names BUILD_DIR/python, into the site-packages directory of each python3 there is (the
# one first on PATH, e.g. pyenv's, and Debian's /usr/bin/python3). Without write access it says
# so and how to use PYTHONPATH instead; it never fails the set-up. docs/python.md.
set -uo pipefail
build="${1:-build/release}"
dir="$(cd "$build/python" 2>/dev/null && pwd)" || {
  echo "granmps: $build/python does not exist (build the release preset first)" >&2
  exit 1
}
seen=""
for py in "$(command -v python3 || true)" /usr/bin/python3; do
  [ -n "$py" ] && [ -x "$py" ] || continue
  site="$("$py" -c 'import site; print(site.getsitepackages()[0])' 2>/dev/null)" || continue
  case " $seen " in *" $site "*) continue ;; esac
  seen="$seen $site"
  if mkdir -p "$site" 2>/dev/null && echo "$dir" >"$site/granmps.pth" 2>/dev/null; then
    echo "granmps: $py imports granmps from $dir ($site/granmps.pth)"
  else
    echo "granmps: cannot write $site/granmps.pth; use PYTHONPATH=$dir with $py" >&2
  fi
done
