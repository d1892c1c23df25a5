"""``python -m stewart_dnn.cli``: the same as ``stewart-dnn``."""

import sys

from . import main

sys.exit(main())
