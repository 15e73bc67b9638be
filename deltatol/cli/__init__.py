"""The ``deltatol`` command line.

One module per command (``info``, ``check``, ``variants``, ``analyze``, ``allocate``,
``compensate``, ``study``, ``calibrate``, ``view``, ``reproduce``: its parser and its run
function), the argument groups they share (:mod:`deltatol.cli.arguments`), the parser
(:mod:`deltatol.cli.parser`) and the process around a command (:mod:`deltatol.cli.process`).
Only light modules are imported here (no numpy, Pinocchio, xacro): ``deltatol --help`` builds the
parser and stops; each command imports what it needs (tests/cli/test_startup.py checks this).
"""

from deltatol.cli.parser import build_parser
from deltatol.cli.process import READER_GONE, main

__all__ = ["READER_GONE", "build_parser", "main"]
