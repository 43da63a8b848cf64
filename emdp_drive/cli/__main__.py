"""``python -m emdp_drive.cli``: the same as the ``emdp-drive`` command."""

import sys

from .commands import main

sys.exit(main())
