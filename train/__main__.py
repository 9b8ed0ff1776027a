"""``python -m train``: the same as ``wmr train``."""

import sys

from train.cli import main

sys.exit(main())
