"""``python -m iiwa_rl_policy`` = ``iiwa-rl``."""

import sys

from iiwa_rl_policy.cli.main import main

sys.exit(main())
