"""``python -m botlab.cli``: the botlab command line."""

import sys

from botlab.cli.app import main

sys.exit(main())
