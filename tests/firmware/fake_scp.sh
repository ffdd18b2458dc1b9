#!/usr/bin/env bash
# scp stand-in for the flash test: fake_scp.sh [-r] SRC... HOST:DEST copies
# locally to DEST (the host part is dropped).
args=()
for a in "$@"; do [ "$a" = "-r" ] || args+=("$a"); done
dest=${args[-1]#*:}
unset 'args[-1]'
exec cp -r "${args[@]}" "$dest"
