"""``python -m fenicsgran``: the command line (:mod:`fenicsgran.cli`)."""
import sys

from fenicsgran.cli import main

sys.exit(main())
