#!/usr/bin/env bash
# The size limits of the code (docs/design.md, "Code"): no function in src/, apps/ or
# python/bindings/ longer than 120 lines unless a line starting "// size-exception:" sits
# within the three lines above its first line, and no source file longer than 700 lines
# unless one of its first 20 lines starts "// size-exception:" (a function's marker further
# down does not excuse its file). Function extents come from
# universal-ctags (start line to end line, both included; lambdas count with the function
# that holds them). Prints the longest functions and files, every exception and why, and
# exits 1 when a limit is broken.
set -euo pipefail
cd "$(dirname "$0")/.."
MAX_FUNCTION_LINES=120
MAX_FILE_LINES=700
status=0
sources=$(git ls-files 'src/*.cpp' 'src/*.hpp' 'apps/*.cpp' 'apps/*.hpp' \
                       'python/bindings/*.cpp' 'python/bindings/*.hpp')

functions=$(echo "$sources" |
    xargs ctags -x --_xformat='%e %n %F %N' --kinds-c++=f --fields=+ne --language-force=C++ -o - |
    awk '$1 != "" && $2 != "" { print $1 - $2 + 1, $3 ":" $2, $4 }' | sort -rn)
echo "longest functions (lines, where, name):"
# awk reads to the end (head would close the pipe early: SIGPIPE under pipefail).
awk 'NR <= 5' <<<"$functions" | sed 's/^/  /'

# The marker of a function: the line starting "// size-exception:" among the three above it.
marker_above() {
    local file=$1 line=$2 from=$(( $2 > 3 ? $2 - 3 : 1 ))
    sed -n "${from},$((line - 1))p" "$file" | grep -m1 '^ *// size-exception:' || true
}
while read -r lines where name; do
    [[ -z "$lines" ]] && continue
    ((lines > MAX_FUNCTION_LINES)) || break  # sorted: the rest are shorter
    file=${where%%:*} line=${where##*:}
    why=$(marker_above "$file" "$line")
    if [[ -n "$why" ]]; then
        echo "exception: $where $name ($lines lines):${why#*size-exception:}"
    else
        echo "$where $name has $lines lines (over $MAX_FUNCTION_LINES) and no size-exception above it"
        status=1
    fi
done <<<"$functions"

echo "longest source files (lines):"
echo "$sources" | xargs wc -l | grep -v ' total$' | sort -rn | awk 'NR <= 5' | sed 's/^/  /'
while read -r lines file; do
    ((lines > MAX_FILE_LINES)) || continue
    why=$(head -n 20 "$file" | grep -m1 '^// size-exception:' || true)
    if [[ -n "$why" ]]; then
        echo "exception: $file ($lines lines):${why#*size-exception:}"
    else
        echo "$file has $lines lines (over $MAX_FILE_LINES) and no size-exception comment"
        status=1
    fi
done < <(echo "$sources" | xargs wc -l | grep -v ' total$')
exit $status
