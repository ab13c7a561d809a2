"""`python -m mjthread` runs `mjthread.cli`."""

import sys

from mjthread.cli import main

sys.exit(main())
