"""``python -m mocon``."""

import sys

from mocon.cli import main

sys.exit(main())
