#!/bin/sh
# A terracut that computes something else: every run with soil 4 % lighter (gamma 17,000
# N/m^3 instead of the experiments' 17,658). The tests of tools/same_forces.py pass it as the
# "new" binary, which must then be found different. $TERRACUT_WRAPPED is the real binary.
exec "$TERRACUT_WRAPPED" "$@" --set soil.gamma=17000
