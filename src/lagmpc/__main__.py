"""``python -m lagmpc`` runs the command line."""

import sys

from .quadrotor.cli import main

sys.exit(main())
