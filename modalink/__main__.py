"""``python -m modalink`` is the ``modalink`` command."""

import sys

from modalink.cli.main import main

sys.exit(main())
