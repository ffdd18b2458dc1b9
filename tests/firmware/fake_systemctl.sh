#!/usr/bin/env bash
# systemctl stand-in: fake_systemctl.sh LOG ARGS... appends ARGS to LOG.
log=$1; shift
echo "$*" >> "$log"
