import sys

from fenicsgran.cli import main

sys.exit(main())
