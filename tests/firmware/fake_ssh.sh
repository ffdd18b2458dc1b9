#!/usr/bin/env bash
# ssh stand-in for the flash test: fake_ssh.sh LOG HOST COMMAND...
# records "HOST COMMAND" in LOG, then runs COMMAND locally with bash.
log=$1; host=$2; shift 2
echo "$host $*" >> "$log"
exec bash -c "$*"
