"""``python3 -m tandem_client``: the command line (see :mod:`tandem_client.cli`)."""

import sys

from .cli import main

sys.exit(main())
