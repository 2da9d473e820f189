"""`python -m dynamac_twin`."""

import os
import sys

from .cli import main

code = main()
# Leave without the interpreter's teardown: every command has closed its node and lingered
# for its last messages, and Cyclone's entity finalisers, run at shutdown in whatever order
# the garbage collector picks, once hung a finished `teach` in dds_delete for minutes (the
# bench waits for it, and CI's twin test with it).
sys.stdout.flush()
sys.stderr.flush()
os._exit(code or 0)
