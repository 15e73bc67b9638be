"""``python -m deltatol.cli``: the command line, as ``python -m deltatol``."""

import sys

from deltatol.cli import main

sys.exit(main())
