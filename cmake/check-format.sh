#!/usr/bin/env bash
# Checks that the tracked C++ files (*.hpp, *.cpp, *.h, outside tests/data)
# are formatted as .clang-format says: runs clang-format --dry-run --Werror
# on them and exits 1, naming the files and showing the changes, if any
# would change. Installs Debian's clang-format if it is missing
# (cmake/install-deps.sh). The configuration is written for clang-format 14
# (Debian 12); another version may disagree on a few lines.
#
#   bash cmake/check-format.sh          check (exit 0: formatted, 1: not)
#   bash cmake/check-format.sh --fix    format those files in place
#
# Environment: MPC_CLANG_FORMAT (the clang-format to run, default
# clang-format; a different one is not installed), MPC_FORMAT_DIFF_LINES
# (lines of changes shown when the check fails, default 400; 0: none).
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

fix=0
case "${1:-}" in
  "") ;;
  --fix) fix=1 ;;
  -h | --help)
    sed -n '2,14p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'
    exit 0
    ;;
  *)
    echo "check-format: unknown argument '$1' (--fix, --help)" >&2
    exit 2
    ;;
esac

clang_format=${MPC_CLANG_FORMAT:-clang-format}
if [ "$clang_format" = clang-format ]; then
  source cmake/install-deps.sh
  MPC_DEB_PACKAGES=(clang-format)
  mpc_install_deps || true
fi
if ! command -v "$clang_format" >/dev/null 2>&1; then
  echo "check-format: $clang_format not found; install clang-format (Debian: apt-get install clang-format)" >&2
  exit 2
fi
version=$("$clang_format" --version)
case "$version" in
  *"version 14."*) ;;
  *) echo "check-format: warning: the configuration is written for clang-format 14, this is: $version" >&2 ;;
esac

if ! git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  echo "check-format: not a git work tree; the files to check are the tracked ones" >&2
  exit 2
fi
files=()
while IFS= read -r -d '' file; do
  # Tracked but deleted in the work tree: nothing to format.
  [ -f "$file" ] && files+=("$file")
done < <(git ls-files -z -- '*.hpp' '*.cpp' '*.h' ':(exclude)tests/data/**')
if [ ${#files[@]} -eq 0 ]; then
  echo "check-format: no C++ files found" >&2
  exit 2
fi

# The files clang-format would change (its diagnostics start with "FILE:LINE:COL: ").
unformatted=()
if ! report=$("$clang_format" --dry-run --Werror "${files[@]}" 2>&1); then
  while IFS= read -r file; do
    unformatted+=("$file")
  done < <(sed -n 's/^\(.*\):[0-9]*:[0-9]*: error: code should be clang-formatted.*/\1/p' \
    <<<"$report" | sort -u)
  if [ ${#unformatted[@]} -eq 0 ]; then
    # A failure that is not a formatting diagnostic (e.g. a bad .clang-format).
    printf '%s\n' "$report" >&2
    echo "check-format: $clang_format failed" >&2
    exit 2
  fi
fi

if [ ${#unformatted[@]} -eq 0 ]; then
  echo "check-format: ${#files[@]} files formatted ($version)"
  exit 0
fi

if [ "$fix" = 1 ]; then
  "$clang_format" -i "${unformatted[@]}"
  echo "check-format: formatted ${#unformatted[@]} of ${#files[@]} files:"
  printf '  %s\n' "${unformatted[@]}"
  exit 0
fi

max_lines=${MPC_FORMAT_DIFF_LINES:-400}
if [ "$max_lines" -gt 0 ]; then
  diffs=$(for file in "${unformatted[@]}"; do
    "$clang_format" "$file" | diff -u --label "a/$file" --label "b/$file" "$file" - || true
  done)
  total=$(wc -l <<<"$diffs")
  head -n "$max_lines" <<<"$diffs"
  if [ "$total" -gt "$max_lines" ]; then
    echo "... ($((total - max_lines)) more lines of changes)"
  fi
  echo
fi
echo "check-format: ${#unformatted[@]} of ${#files[@]} files are not formatted as .clang-format says:" >&2
printf '  %s\n' "${unformatted[@]}" >&2
echo "check-format: run 'bash cmake/check-format.sh --fix' to format them (or mark a region" >&2
echo "              that must keep its layout with // clang-format off ... // clang-format on)" >&2
exit 1
