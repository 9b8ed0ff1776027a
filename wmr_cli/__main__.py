"""``python -m wmr_cli ARGS``: the ``wmr`` command without its console script."""

import sys

from wmr_cli.wmr import main

sys.exit(main())
