"""``python -m hil_campaigns.cli``: the ``hil`` command line."""

import sys

from hil_campaigns.cli import main

sys.exit(main())
