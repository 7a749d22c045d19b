"""``python -m biogait.cli``: the ``biogait`` command."""

import sys

from . import main

sys.exit(main())
