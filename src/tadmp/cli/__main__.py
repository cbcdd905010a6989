"""``python -m tadmp.cli``: the ``tadmp`` command."""

import sys

from tadmp.cli import main

sys.exit(main())
