#!/usr/bin/env bash
# The size limits of the code (docs/design.md, "Code"): no function in src/packetgrid/sim,
# src/packetgrid/net or apps/ longer than 120 lines, and no source file longer than 700 lines
# unless it says why in a line starting "// size-exception:". Function extents come from
# universal-ctags (start line to end line, both included; lambdas count with the function
# that holds them). Prints the longest functions and exits 1 when a limit is broken.
set -euo pipefail
cd "$(dirname "$0")/.."
MAX_FUNCTION_LINES=120
MAX_FILE_LINES=700
status=0

functions=$(git ls-files 'src/packetgrid/sim/*.cpp' 'src/packetgrid/sim/*.hpp' \
                         'src/packetgrid/net/*.cpp' 'src/packetgrid/net/*.hpp' \
                         'apps/*.cpp' 'apps/*.hpp' |
    xargs ctags -x --_xformat='%e %n %F %N' --kinds-c++=f --fields=+ne --language-force=C++ -o - |
    awk '$1 != "" && $2 != "" { print $1 - $2 + 1, $3 ":" $2, $4 }' | sort -rn)
echo "longest functions in sim, net and apps (lines, where, name):"
# awk reads to the end (head would close the pipe early: SIGPIPE under pipefail).
awk 'NR <= 5' <<<"$functions" | sed 's/^/  /'
long=$(echo "$functions" | awk -v max=$MAX_FUNCTION_LINES '$1 > max')
if [[ -n "$long" ]]; then
    echo "functions over $MAX_FUNCTION_LINES lines:"
    echo "$long" | sed 's/^/  /'
    status=1
fi

echo "longest source files (lines):"
git ls-files 'src/*.cpp' 'src/*.hpp' 'apps/*.cpp' 'apps/*.hpp' | xargs wc -l | grep -v ' total$' |
    sort -rn | awk 'NR <= 5' | sed 's/^/  /'
while read -r lines file; do
    if ((lines > MAX_FILE_LINES)) && ! grep -q '^// size-exception:' "$file"; then
        echo "$file has $lines lines (over $MAX_FILE_LINES) and no size-exception comment"
        status=1
    fi
done < <(git ls-files 'src/*.cpp' 'src/*.hpp' 'apps/*.cpp' 'apps/*.hpp' | xargs wc -l |
         grep -v ' total$')
exit $status
