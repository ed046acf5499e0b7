"""``python -m adaptpnp_cli.bench``."""

import sys

from adaptpnp_cli.bench.cli import main

sys.exit(main())
