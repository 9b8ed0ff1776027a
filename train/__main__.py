"""``python -m wmr_train``: the same as ``wmr train``."""

import sys

from wmr_train.cli import main

sys.exit(main())
