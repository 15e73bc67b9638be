"""``python -m deltatol``: the command line (:mod:`deltatol.cli`)."""

import sys

from deltatol.cli import main

sys.exit(main())
